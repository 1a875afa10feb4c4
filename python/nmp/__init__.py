"""nmp: high-precision motion control for nonminimum-phase systems.

The Python face of the nmp library (the compiled ``nmp._nmp``): plants, references,
feedforward design and the 2-DOF simulation with numpy arrays in and out, and the studies
(``compare``, ``advise``, ``sweep``, ``robust``, ``mrff``, ``wave``, ``pneumatic``) returning
the same records as the CLI's ``--json`` as dicts and lists.

A plant argument may be a :class:`Plant`, a library spec (``"stage-case8"``,
``"gantry:lm=0.3"``; :func:`plants` lists them), the path of a TOML plant file, or a
continuous-time transfer function with ``num`` and ``den`` (a ``control.TransferFunction``,
for instance).

A reference argument (``traj``) may be a :class:`Reference` (:func:`step`,
:meth:`Reference.piecewise`), a spec string ``"step[:height=…,duration=…,degree=…,start=…]"``
(the polynomial step of odd degree from 0 to ``height`` over ``duration`` seconds from
``start``), or the path of a TOML reference file; ``None`` is the default step
(``DEFAULT_TRAJ``, its degree raised to ``2n - 1`` for a plant of order ``n > 8``).

The feedback of the 2-DOF loop acts on ``y_nominal - y``, the design model's output less the
plant's, not on ``r - y``: on the nominal plant it sees no error and its input ``u_fb`` is
zero, the feedforward alone tracks; it acts on model mismatch (``true_plant``), on the
perturbed plants of :func:`robust` and on sensor noise. ``wrong_error=True`` in
:func:`simulate` makes it act on ``r - y`` (Fig. 2.23).

Errors: bad input raises ``ValueError`` with the library's message (the CLI's, after
``nmp: ``), constraints no input meets :class:`InfeasibleError` (a ``ValueError``), internal
failures (a panic included) ``RuntimeError``. A keyword's value of the wrong type (``"no"`` for
a bool, ``3`` for a method name, ``2.5`` for a count) raises ``TypeError`` naming the keyword,
a negative count (``trials=-1``) ``ValueError`` in the CLI's words. Where a list is expected
(``methods``, ``lines``, ``band``, ``preactuation``) a str is read as the CLI reads the flag:
``"zpetc,pptc"`` (commas), ``"0.5:1000"`` (colons).
"""

import os as _os
import typing as _t

import numpy as _np

from . import _nmp, records
from ._nmp import (
    DEFAULT_MAX_SECONDS,
    DEFAULT_PHASE_MARGIN_DEG,
    DEFAULT_TRAJ,
    DEFAULT_TS,
    InfeasibleError,
    Plant,
    Reference,
    methods,
    plants,
)

__version__: str = _nmp.__version__

__all__ = [
    "DEFAULT_MAX_SECONDS",
    "DEFAULT_PHASE_MARGIN_DEG",
    "DEFAULT_TRAJ",
    "DEFAULT_TS",
    "InfeasibleError",
    "Plant",
    "Reference",
    "advise",
    "cases",
    "fit",
    "frf",
    "learn",
    "learn_from_trial",
    "robust",
    "compare",
    "design",
    "export",
    "methods",
    "mrff",
    "plant",
    "plants",
    "records",
    "pneumatic",
    "simulate",
    "step",
    "sweep",
    "tables",
    "wave",
]


class _TransferFunction(_t.Protocol):
    """A continuous-time transfer function object (``control.TransferFunction``)."""

    num: _t.Any
    den: _t.Any


# the types of the functions' arguments (private, so that they stay out of the API)
_Record = _t.Dict[str, _t.Any]
_PlantLike = _t.Union[Plant, str, _os.PathLike[str], _TransferFunction]
_TrajLike = _t.Union[Reference, str, _os.PathLike[str], None]
_ControllerLike = _t.Union[_t.Dict[str, _t.Any], str, _os.PathLike[str], None]
_Limit = _t.Union[float, int, str, None]


def _coefficients(x: _t.Any) -> _t.List[float]:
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


def plant(x: _PlantLike, name: _t.Optional[str] = None) -> Plant:
    """A :class:`Plant` from any plant argument.

    Parameters
    ----------
    x : Plant, str, os.PathLike or transfer function
        A ``Plant`` (returned as is), a library spec (``"stage-case8"``,
        ``"gantry:lm=0.3"``), the path of a TOML plant file, or a continuous-time transfer
        function object with ``num`` and ``den`` (duck-typed: a ``control.TransferFunction``;
        a discrete one, ``dt`` not 0, is refused).
    name : str, optional
        The name of a plant made from a transfer function (default ``"tf"``).

    Returns
    -------
    Plant

    Raises
    ------
    ValueError
        A bad spec, file or transfer function (the library's message).
    TypeError
        ``x`` is none of the above.

    Examples
    --------
    >>> import nmp
    >>> p = nmp.plant("stage-case8")
    >>> p.order
    5
    >>> [complex(z) for z in p.zeros]
    [(140+0j), (250+0j)]
    """
    if isinstance(x, Plant):
        return x
    if isinstance(x, (str, _os.PathLike)):
        return Plant.from_spec(_os.fspath(x))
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


# the functions below take a parameter named `plant`, which hides the function
_as_plant = plant


def _request(args: _t.Dict[str, _t.Any]) -> _t.Dict[str, _t.Any]:
    """The keyword arguments of a study's request (``nmp::study::request``): the function's
    own with its ``**limits`` merged, plants as :class:`Plant`, paths as strings."""
    kw = dict(args)
    kw.update(kw.pop("limits", None) or {})
    for key in ("plant", "true_plant"):
        if kw.get(key) is not None:
            kw[key] = _as_plant(kw[key])
    if kw.get("traj") is not None:
        kw["traj"] = _traj(kw["traj"])
    if kw.get("controller") is not None:
        kw["controller"] = _controller(kw["controller"])
    for key in ("data", "frf", "ff", "trial"):
        if isinstance(kw.get(key), _os.PathLike):
            kw[key] = _os.fspath(kw[key])
    return kw


def _traj(x: _TrajLike) -> _t.Union[Reference, str, None]:
    return _os.fspath(x) if isinstance(x, _os.PathLike) else x


def _controller(x: _ControllerLike) -> _t.Union[_t.Dict[str, _t.Any], str, None]:
    return _os.fspath(x) if isinstance(x, _os.PathLike) else x


def step(
    height: float = 1.6e-3, duration: float = 0.05, degree: int = 15, start: float = 0.0
) -> Reference:
    """The polynomial step reference (:meth:`Reference.step`).

    Parameters
    ----------
    height : float
        The move, from 0 to ``height`` (output unit, metres on the stages).
    duration : float
        Its duration [s].
    degree : int
        Odd polynomial degree ``2k + 1`` (1 to 47): its first ``k`` derivatives vanish at both
        ends. An order-``n`` plant needs ``n - 1`` continuous derivatives (degree ``2n - 1``).
    start : float
        When the move starts [s].

    Returns
    -------
    Reference

    Examples
    --------
    >>> import nmp
    >>> r = nmp.step(1.6e-3, 0.05)
    >>> r.eval([0.0, 0.025, 0.05], 0).tolist()
    [0.0, 0.0008, 0.0016]
    """
    return Reference.step(height, duration, degree, start)


_TRAJ_DOC = """traj : Reference, str, os.PathLike or None
        The reference: a :class:`Reference`, a spec
        ``"step[:height=…,duration=…,degree=…,start=…]"`` or the path of a TOML reference file;
        ``None``: ``DEFAULT_TRAJ`` (1.6 mm in 50 ms, degree 15, raised to ``2n - 1`` for a plant
        of order ``n > 8``)."""


def design(
    plant: _PlantLike,
    method: str,
    ts: float = DEFAULT_TS,
    traj: _TrajLike = None,
    preactuation: _t.Optional[float] = None,
    until: _t.Optional[float] = None,
    max_samples: _t.Optional[int] = None,
    **limits: _Limit,
) -> _Record:
    """Design the feedforward ``method`` for ``plant`` and the reference ``traj`` (``nmp
    design``).

    Parameters
    ----------
    plant : Plant, str, os.PathLike or transfer function
        The design model (see :func:`plant`).
    method : str
        A method name (:func:`methods` lists them: ``"pptc"``, ``"zpetc"``, …).
    ts : float
        The sampling period T_u [s].
    {traj}
    preactuation : float, optional
        The preactuation time [s] (how long before the motion the input may start; ``None``:
        the method's default, for PPTC long enough that truncation stays below 1e-12 of the
        move; the finite-preactuation methods need one).
    until : float, optional
        The end of the window [s], after the end of the motion (default: the motion plus four
        durations, or the postactuation's settling time).
    max_samples : int, optional
        The most samples and intersample points the design may store (default 5e7); larger
        ones are refused with their count before they allocate.
    **limits
        ``frame_samples`` (samples per frame ``N >= n`` of the multirate methods),
        ``redundancy`` (FPPTC's ``n_r``), ``mode`` (the mode the modal schemes make exact, 0
        the slowest), bounds of the constrained methods (``mintime``, ``optmrff``): ``umax``,
        ``umin`` (default ``-umax``), ``ymax``, ``ymin``, ``emax`` (sets ``emin = -emax``),
        ``emin``, and their ``objective`` (``"e1"``, ``"e2"``, ``"einf"``, ``"du"``); the CLI's
        options of the same names.

    Returns
    -------
    dict
        ``t``, ``u``, ``y_nominal`` (float64 arrays of one length: the input table from
        ``t[0]``, each value held for one sample, and the design model's output at the same
        samples), ``u_final`` (held after the table), ``k0`` (index of the first sample),
        ``method``, ``ts`` and ``diagnostics`` (``frame_samples``, ``preactuation_time``,
        ``preview_samples``, ``lifted_condition_number``,
        ``lifted_condition_number_balanced``, ``shift``, ``notes``).

    Raises
    ------
    ValueError
        Bad input, or a method that does not apply to the plant (the library's message).
    TypeError
        No method (``None``) or a method that is not a str, a keyword of the wrong type.
    InfeasibleError
        No input meets the bounds.

    Examples
    --------
    >>> import nmp
    >>> ff = nmp.design("stage-case8", "pptc")
    >>> ff["u"].dtype, ff["diagnostics"]["frame_samples"]
    (dtype('float64'), 5)
    """
    return _nmp.design(**_request(locals()))


def export(
    plant: _PlantLike,
    method: _t.Optional[str] = None,
    out: _t.Union[str, _os.PathLike[str], None] = None,
    ts: float = DEFAULT_TS,
    traj: _TrajLike = None,
    preactuation: _t.Optional[float] = None,
    until: _t.Optional[float] = None,
    controller: _ControllerLike = None,
    phase_margin: float = DEFAULT_PHASE_MARGIN_DEG,
    max_samples: _t.Optional[int] = None,
    ff: _t.Union[str, _os.PathLike[str], None] = None,
    **limits: _Limit,
) -> _Record:
    """Export the design ``method`` on ``plant`` for a C controller (``nmp export``): the
    feedforward table and nominal output, the feedback sections, the sampled plant and the
    simulated run, for the nmp-c crate's ABI (``crates/nmp-c/include/nmp.h``).

    Parameters
    ----------
    plant, method, ts, traj, preactuation, until, max_samples, **limits
        As in :func:`design`.
    out : str or os.PathLike, optional
        A directory to write ``nmp_design.h`` and ``design.json`` into, as ``nmp export
        --out`` does: the files go into a staging directory beside it first and are renamed
        into place (the whole directory, if it is new), so a failure leaves neither a
        half-written file nor a partial directory; ``None``: nothing is written.
    controller, phase_margin
        As in :func:`simulate`: the feedback sections exported (the automatic PID by default).
    ff : str or os.PathLike, optional
        A feedforward table to export instead of designing one (the CSV of ``nmp design
        --out`` or ``nmp learn --out``; e.g. what :func:`learn_from_trial` gave, written as
        CSV), exported as it is: give it without ``method`` (the record's ``method`` is
        ``table``); ``method`` is required otherwise.

    Returns
    -------
    dict
        ``design``: the record of ``design.json`` (``nmp_version``, ``plant``, ``method``,
        ``traj``, ``units``, ``ts``, ``k0``, ``t0``, ``u_ff``, ``u_ff_final``, ``y_nominal``,
        ``y_nominal_final``, ``frame_samples``, ``preactuation_time``, ``feedback`` with
        ``source`` and ``sections`` (``[b0, b1, b2, a1, a2]`` each), ``plant_model`` with
        ``order``, ``a`` (row-major), ``b``, ``c``, ``d``, and ``run`` with ``start``,
        ``t_start``, ``samples``, ``reference``); ``header``: the text of ``nmp_design.h``.

    Raises
    ------
    ValueError
        Bad input, or what C cannot run: ``fb-only`` (no feedforward table), a sampled plant
        above the C ABI's 32 states, a controller of more than 6 sections; an ``out`` that
        cannot be written (the path and the reason).
    """
    args = dict(locals())
    args.pop("out")
    result: _Record = _nmp.export(**_request(args))
    if out is not None:
        _write_export(_os.fspath(out), result)
    return result


def _write_export(out: str, result: _Record) -> None:
    """``nmp_design.h`` and ``design.json`` into ``out`` as ``nmp export --out`` writes them:
    into a staging directory beside ``out``, then renamed into place (the whole directory if
    it is new); a failure removes the staging directory and raises ``ValueError`` with the
    path and the reason."""
    import json
    import shutil

    files = {
        "nmp_design.h": result["header"],
        "design.json": json.dumps(result["design"], indent=2, sort_keys=True) + "\n",
    }
    if _os.path.exists(out) and not _os.path.isdir(out):
        raise ValueError(f"the export directory '{out}' exists and is not a directory")
    target = _os.path.abspath(out)
    parent, name = _os.path.split(target)
    stage = _os.path.join(parent, f".{name}.{_os.getpid()}.tmp")
    try:
        _os.makedirs(parent, exist_ok=True)
        _os.makedirs(stage, exist_ok=True)
        for file, text in files.items():
            with open(_os.path.join(stage, file), "w", encoding="utf-8") as f:
                f.write(text)
        if _os.path.isdir(target):
            for file in files:
                _os.replace(_os.path.join(stage, file), _os.path.join(target, file))
            _os.rmdir(stage)
        else:
            _os.rename(stage, target)
    except OSError as e:
        shutil.rmtree(stage, ignore_errors=True)
        raise ValueError(
            f"cannot create the export directory '{out}': {e.strerror or e}"
        ) from e


def simulate(
    plant: _PlantLike,
    method: str,
    ts: float = DEFAULT_TS,
    traj: _TrajLike = None,
    preactuation: _t.Optional[float] = None,
    until: _t.Optional[float] = None,
    feedback: bool = True,
    controller: _ControllerLike = None,
    phase_margin: float = DEFAULT_PHASE_MARGIN_DEG,
    true_plant: _t.Optional[_PlantLike] = None,
    wrong_error: bool = False,
    max_samples: _t.Optional[int] = None,
    **limits: _Limit,
) -> _Record:
    """Design ``method`` on ``plant`` and simulate the 2-DOF loop (``nmp simulate``).

    The plant is simulated exactly (ZOH), between the samples too. The feedback acts on
    ``y_nominal - y``, the design model's output less the plant's: on the nominal plant it
    sees no error and ``u_fb`` is zero, the feedforward alone tracks; it acts where the plant
    driven is not the model (``true_plant``). ``wrong_error=True`` makes it act on ``r - y``
    instead (Fig. 2.23).

    Parameters
    ----------
    plant : Plant, str, os.PathLike or transfer function
        The design model (see :func:`plant`); also the plant driven unless ``true_plant``.
    method : str
        A method name (:func:`methods`); ``"fb-only"`` is the feedback alone.
    ts : float
        The sampling period T_u [s].
    {traj}
    preactuation : float, optional
        The preactuation time [s] (``None``: the method's default).
    until : float, optional
        The end of the simulated window [s], after the end of the motion (default: the
        motion plus four durations, or the postactuation's settling time).
    feedback : bool
        ``False``: the feedforward alone, open loop (a bool: ``"no"`` or ``0`` is a
        ``TypeError``, as for every bool keyword).
    controller : dict, str, os.PathLike or None
        The feedback controller: a dict with a controller file's contents
        (``{"pid": {"kp": 5000.0, "ki": 1e4, "kd": 30.0, "tau_d": 1e-3}}``, or ``"tf"`` /
        ``"zpk"`` sections) or the path of such a TOML file; ``None``: the automatic PID with
        its shaping filter designed for ``phase_margin``. A controller that makes the loop
        unstable is refused; one with small margins runs, with a note in
        ``metrics["feedback"]["notes"]``.
    phase_margin : float
        The phase margin [deg] the automatic PID is designed for.
    true_plant : Plant, str, os.PathLike, transfer function or None
        The plant actually driven (model mismatch); ``None``: ``plant`` itself. The
        feedforward and ``y_nominal`` stay those of ``plant``.
    wrong_error : bool
        Let the feedback act on ``r - y`` (the wrong 2-DOF error of Fig. 2.23).
    max_samples : int, optional
        The most samples and intersample points the run may store (tables and traces; default
        5e7); larger runs are refused with their count before they allocate.
    **limits
        As :func:`design`: ``frame_samples``, ``redundancy``, ``mode``, ``umax``, ``umin``,
        ``ymax``, ``ymin``, ``emax``, ``emin``, ``objective``.

    Returns
    -------
    dict
        ``metrics``: the record of ``nmp simulate --json`` (largest errors at the samples, the
        frames and between the samples, peak inputs, the ``feedback`` record with its margins
        and notes); ``trace``: float64 arrays at the samples, ``t``, ``r``, ``y``,
        ``y_nominal``, ``u_ff``, ``u_fb``, ``u`` (``u_ff + u_fb``), ``error`` (``r - y``);
        ``intersample``: ``t``, ``r``, ``y``, ``error`` on the fine grid (20 points a sample).

    Raises
    ------
    ValueError
        Bad input, a method that does not apply, a controller that destabilizes the loop.
    InfeasibleError
        No input meets the bounds.

    Examples
    --------
    >>> import nmp
    >>> out = nmp.simulate("stage-case8", "pptc")
    >>> f"{out['metrics']['max_error_frames']:.1e} m at the frames, {out['metrics']['max_error_samples']:.3e} m on the samples"
    '1.6e-16 m at the frames, 4.913e-09 m on the samples'
    >>> out["trace"]["error"].shape == out["trace"]["t"].shape
    True
    """
    return _nmp.simulate(**_request(locals()))


def compare(
    plant: _t.Optional[_PlantLike] = None,
    traj: _TrajLike = None,
    ts: float = DEFAULT_TS,
    methods: _t.Union[str, _t.Sequence[str], None] = None,
    controller: _ControllerLike = None,
    phase_margin: float = DEFAULT_PHASE_MARGIN_DEG,
    preactuation: _t.Optional[float] = None,
    **limits: _Limit,
) -> records.CompareReport:
    """Every method (or ``methods``) on one plant and move in the 2-DOF loop (``nmp compare``).

    Parameters
    ----------
    plant : Plant, str, os.PathLike, transfer function or None
        The plant (``None``: ``"stage-case8"``).
    {traj}
    ts : float
        The sampling period [s].
    methods : sequence of str or str, optional
        The method names (default: every method); a str is the CLI's comma-separated
        ``--methods`` list (``"zpetc,pptc"``; ``"pptc"`` one method).
    controller : dict, str, os.PathLike or None
        The feedback controller, as in :func:`simulate`.
    phase_margin : float
        The phase margin [deg] of the automatic PID.
    preactuation : float, optional
        The preactuation budget [s] of the finite-preactuation methods (default 2.4 τ).
    **limits
        As :func:`design`.

    Returns
    -------
    dict
        The record of ``nmp compare --json`` (``methods`` a list of records, one a method,
        which ``pandas.DataFrame`` takes as they are).

    Examples
    --------
    >>> import nmp
    >>> table = nmp.compare(methods=["zpetc", "pptc"])
    >>> [(m["method"], f"{m['max_error_samples']:.3e}") for m in table["methods"]]
    [('zpetc', '1.009e-03'), ('pptc', '4.913e-09')]
    """
    return _t.cast(records.CompareReport, _nmp.run_study("compare", **_request(locals())))


def advise(
    plant: _PlantLike,
    traj: _TrajLike = None,
    ts: float = DEFAULT_TS,
    preactuation_budget: _t.Optional[float] = None,
    controller: _ControllerLike = None,
    **limits: _Limit,
) -> records.AdviseReport:
    """Chapter 9's guide for the preactuation you can afford (``nmp advise``).

    Parameters
    ----------
    plant : Plant, str, os.PathLike or transfer function
        The plant.
    {traj}
    ts : float
        The sampling period [s].
    preactuation_budget : float, optional
        The preactuation [s] the application allows: ``None`` unlimited (PPTC), a finite one
        (FPPTC and its rivals), 0 none (optmrff and the single-rate methods).
    controller : dict, str, os.PathLike or None
        The feedback controller, as in :func:`simulate`.
    **limits
        ``umax`` and ``emax`` bound the candidates (and the constrained designs); the rest as
        :func:`design`.

    Returns
    -------
    dict
        The record of ``nmp advise --json``: ``recommendation``, ``guide``, ``class``,
        ``reason``, ``smallest_error``, ``candidates``.

    Examples
    --------
    >>> import nmp
    >>> a = nmp.advise("stage-case8", preactuation_budget=0.02)
    >>> a["recommendation"], a["class"]
    ('fpptc', 'finite preactuation')
    """
    return _t.cast(records.AdviseReport, _nmp.run_study("advise", **_request(locals())))


def sweep(
    plant: _t.Optional[_PlantLike] = None,
    methods: _t.Union[str, _t.Sequence[str], None] = None,
    preactuation: _t.Union[_t.Tuple[float, float, int], str] = (0.5, 8.0, 16),
    in_tau: bool = True,
    traj: _TrajLike = None,
    ts: float = DEFAULT_TS,
    controller: _ControllerLike = None,
) -> records.SweepReport:
    """The largest error against the preactuation time (``nmp sweep``; Figs. 3.7, 9.1).

    Parameters
    ----------
    plant : Plant, str, os.PathLike, transfer function or None
        The plant (``None``: ``"stage-case8"``).
    methods : sequence of str or str, optional
        The method names, or a str, the CLI's comma-separated ``--methods`` list; default
        {sweep_methods}.
    preactuation : (float, float, int) or str
        ``(FROM, TO, COUNT)``: ``COUNT`` preactuation times from ``FROM`` to ``TO`` (or the
        CLI's ``"FROM:TO:COUNT"``).
    in_tau : bool
        ``FROM`` and ``TO`` in units of τ, the time constant of the slowest unstable zero
        (``False``: seconds).
    {traj}
    ts : float
        The sampling period [s].
    controller : dict, str, os.PathLike or None
        The feedback controller, as in :func:`simulate`.

    Returns
    -------
    dict
        The record of ``nmp sweep --json``.
    """
    return _t.cast(records.SweepReport, _nmp.run_study("sweep", **_request(locals())))


def robust(
    plant: _t.Optional[_PlantLike] = None,
    perturb: _t.Optional[str] = None,
    methods: _t.Union[str, _t.Sequence[str], None] = None,
    samples: int = 500,
    seed: int = 1,
    distribution: str = "uniform",
    quantization: float = 0.0,
    noise: float = 0.0,
    sweep: _t.Optional[str] = None,
    traj: _TrajLike = None,
    ts: float = DEFAULT_TS,
    preactuation: _t.Optional[float] = None,
    controller: _ControllerLike = None,
    phase_margin: float = DEFAULT_PHASE_MARGIN_DEG,
    max_seconds: float = DEFAULT_MAX_SECONDS,
    **limits: _Limit,
) -> records.RobustReport:
    """Every method designed on the nominal plant and run on perturbed plants, and/or the
    sensitivity sweep of one parameter (``nmp robust``).

    The feedback is the nominal plant's and acts on ``y_nominal - y`` (the sensor's reading,
    with ``quantization`` and ``noise``), so it acts on the mismatch of each perturbed plant.
    The first runs are timed and a study estimated beyond ``max_seconds`` is refused with a
    ``ValueError`` that gives the estimate.

    Parameters
    ----------
    plant : Plant, str, os.PathLike, transfer function or None
        The nominal plant (``None``: ``"stage-case8"``).
    perturb : str, optional
        Relative uncertainties of the ZPK form: ``"gain=5%,wn=3%,zeta=30%,delay=0:200e-6"``
        (``gain`` the gain, ``wn`` every pole's and zero's natural frequency, ``zeta`` every
        complex pair's damping, ``delay=LO:HI`` an extra input delay in seconds), or
        ``"fit"``: each root's spread from the plant file's measured ``[uncertainty]`` (what
        :func:`fit` writes with ``out``), reported in ``fit_spread``. No default, as ``nmp
        robust`` has none: give ``perturb``, ``sweep`` or both (neither is a ``ValueError``).
    methods : sequence of str or str, optional
        The method names, or a str, the CLI's comma-separated ``--methods`` list; default
        {robust_methods}.
    samples : int
        The number of perturbed plants (at least 1).
    seed : int
        The seed of the draws (the same seed gives the CLI's draws).
    distribution : str
        ``"uniform"`` on ``[-a, a]`` or ``"normal"`` with σ = a, truncated at 3σ.
    quantization : float
        The encoder step of the sensor (0: none).
    noise : float
        The RMS of the sensor's white noise (0: none).
    sweep : str, optional
        The sensitivity sweep ``"PARAM:FROM:TO:N"``, ``PARAM`` one of ``gain``, ``wn``,
        ``zeta``, ``delay``, ``pole<i>.wn``, ``pole<i>.zeta``, ``zero<i>.wn``,
        ``zero<i>.zeta`` (root groups numbered from 1 by natural frequency, a pair once; an
        integrator has no natural frequency, a real root no damping), e.g.
        ``"pole2.wn:-10%:10%:21"``. At least one of ``perturb`` and ``sweep``.
    {traj}
    ts : float
        The sampling period [s].
    preactuation : float, optional
        The preactuation budget [s] of the finite-preactuation methods.
    controller : dict, str, os.PathLike or None
        The feedback controller, as in :func:`simulate`.
    phase_margin : float
        The phase margin [deg] of the automatic PID.
    max_seconds : float
        The time budget [s] (``DEFAULT_MAX_SECONDS``, 600 s).
    **limits
        As :func:`design`.

    Returns
    -------
    dict
        The record of ``nmp robust --json``.

    Examples
    --------
    >>> import nmp
    >>> study = nmp.robust("stage-case8", perturb="wn=3%", methods=["zpetc", "pptc"], samples=20)
    >>> [(m["method"], f"{m['median']:.3e}") for m in study["methods"]]
    [('zpetc', '1.015e-03'), ('pptc', '1.118e-04')]
    """
    return _t.cast(records.RobustReport, _nmp.run_study("robust", **_request(locals())))


def learn(
    plant: _t.Optional[_PlantLike] = None,
    true_plant: _t.Optional[_PlantLike] = None,
    perturb: _t.Optional[str] = None,
    method: str = "pptc",
    trials: int = 10,
    samples: int = 50,
    seed: int = 1,
    distribution: str = "uniform",
    noise: float = 0.0,
    quantization: float = 0.0,
    change_weight: _t.Optional[float] = None,
    input_weight: _t.Optional[float] = None,
    learning_gain: _t.Optional[float] = None,
    law: str = "norm-optimal",
    error_filter_hz: _t.Optional[float] = None,
    frf: _t.Union[str, _os.PathLike[str], None] = None,
    trial_start: _t.Optional[float] = None,
    feedback: bool = True,
    traj: _TrajLike = None,
    ts: float = DEFAULT_TS,
    preactuation: _t.Optional[float] = None,
    until: _t.Optional[float] = None,
    controller: _ControllerLike = None,
    phase_margin: float = DEFAULT_PHASE_MARGIN_DEG,
    **limits: _Limit,
) -> records.LearnReport:
    """Iterative learning control on the feedforward, in simulation (``nmp learn``).

    ``method``'s feedforward is designed on ``plant`` (the model), then run ``trials`` times
    after a first run on each true plant (``true_plant``, or ``samples`` plants drawn by
    ``perturb`` as in :func:`robust`), each trial with fresh sensor noise; after each trial the
    feedforward is corrected by norm-optimal ILC on the nominal loop (``nmp::learn``).

    Parameters
    ----------
    plant : Plant, str, os.PathLike, transfer function or None
        The model (``None``: ``"stage-case8"``).
    true_plant : Plant, str, os.PathLike or transfer function, optional
        The plant the trials run on (or give ``perturb``).
    perturb : str, optional
        The plants the trials run on, drawn from the model (e.g. ``"wn=3%"``).
    method : str
        The method the learning starts from.
    trials : int
        Learning trials after the first run (trial 0).
    samples, seed, distribution : optional
        The draws of ``perturb`` (and the seed of the noise).
    noise, quantization : float
        The sensor's noise RMS and quantization step [output unit].
    change_weight, input_weight : float, optional
        The weights of the input's change and of the input, relative to the loop's largest
        gain squared (default: 1e-10 and 0 without noise, 1e-8 and 0 with it).
    learning_gain : float, optional
        The fraction of the optimal change taken each trial (default: 1, lowered where a
        trial would amplify the error on a plant; ``contraction`` in the record).
    law : str
        ``"norm-optimal"`` or ``"inverse"`` (the lifted pseudo-inverse of the nominal loop,
        with ``learning_gain``: default 1, or 0.5 with noise).
    error_filter_hz : float, optional
        The cutoff [Hz] of a zero-phase low-pass on the measured error before each update.
    frf : str or os.PathLike, optional
        A measured FRF of the plant (what :func:`frf` writes): the law's one-trial
        amplification on the measured loop (``frf_contraction`` in the record), the gain
        lowered where it exceeds 1.
    trial_start : float, optional
        The trial's first sample's time [s] (default: the starting feedforward's first
        sample); earlier, the feedforward starts at zero there and the learning may preactuate.
    feedback : bool
        Close the loop (``False``: the feedforward alone).
    traj, ts, preactuation, until, controller, phase_margin, **limits
        As in :func:`simulate`.

    Returns
    -------
    dict
        The record of ``nmp learn --json``: ``trials[]`` with ``median_max_error``,
        ``p90_max_error``, ``max_max_error``, ``median_max_error_intersample``,
        ``median_rms_error``, ``max_abs_input``; ``monotone_fraction``, ``diverged_fraction``.
    """
    return _t.cast(records.LearnReport, _nmp.run_study("learn", **_request(locals())))


def learn_from_trial(
    ff: _t.Union[str, _os.PathLike[str]],
    trial: _t.Union[str, _os.PathLike[str]],
    plant: _t.Optional[_PlantLike] = None,
    noise: float = 0.0,
    change_weight: _t.Optional[float] = None,
    input_weight: _t.Optional[float] = None,
    learning_gain: _t.Optional[float] = None,
    law: str = "norm-optimal",
    error_filter_hz: _t.Optional[float] = None,
    frf: _t.Union[str, _os.PathLike[str], None] = None,
    feedback: bool = True,
    traj: _TrajLike = None,
    ts: float = DEFAULT_TS,
    controller: _ControllerLike = None,
    phase_margin: float = DEFAULT_PHASE_MARGIN_DEG,
) -> _t.Dict[str, _t.Any]:
    """On the machine: the next feedforward from the one that ran and a measured trial
    (``nmp learn --ff FF --trial TRIAL``).

    Parameters
    ----------
    ff : str or os.PathLike
        The feedforward that ran: the CSV of ``nmp design --out`` (``t,u,y_nominal``) or of a
        previous ``nmp learn --out``.
    trial : str or os.PathLike
        The measured trial: a CSV with ``t`` and ``error`` (``r - y``) or ``y``, on the same
        samples.
    plant : Plant, str, os.PathLike, transfer function or None
        The model the update learns on (``None``: ``"stage-case8"``).
    noise, change_weight, input_weight, learning_gain, law, error_filter_hz, frf
        As in :func:`learn`.
    feedback, traj, ts, controller, phase_margin
        As in :func:`simulate`: the loop the trial ran in.

    Returns
    -------
    dict
        ``t``, ``u``, ``y_nominal`` (float64 arrays: the next feedforward, to write as CSV
        with the same header) and ``report`` (``measured_max_error``,
        ``predicted_max_error``, ``law``, ``weights``, ``notes``).
    """
    return _nmp.learn_from_trial(**_request(locals()))


def mrff(
    plant: _t.Optional[_PlantLike] = None, ts: float = DEFAULT_TS, traj: _TrajLike = None
) -> records.MrffReport:
    """The multirate feedforward realizations and Table 6.1 (``nmp mrff``).

    Parameters
    ----------
    plant : Plant, str, os.PathLike, transfer function or None
        The plant (``None``: ``"ch6"``).
    ts : float
        The sampling period [s].
    {traj}

    Returns
    -------
    dict
        The record of ``nmp mrff --json``.

    Examples
    --------
    >>> import nmp
    >>> [(r["name"], r["frame_samples"], f"{r['condition_number']:.3e}") for r in nmp.mrff()["realizations"]]
    [('ccf', 4, '1.360e+11'), ('modal', 2, '4.996e+03')]
    """
    return _t.cast(records.MrffReport, _nmp.run_study("mrff", **_request(locals())))


def wave(
    length: float = 2.2,
    position: float = 0.0,
    k1: float = 0.92,
    k2: float = 0.92,
    c0: float = 343.4,
    modes: int = 3,
    points: int = 0,
    crossover: _t.Optional[float] = None,
    traces: bool = False,
) -> records.WaveReport:
    """The damped wave model of a chamber (8.25), its wave cancellation filter (8.34) and the
    pressure loop of Fig. 8.15 with and without it (``nmp wave``; Chapter 8).

    Parameters
    ----------
    length : float
        The chamber length L [m] (Table 8.2: 2.2).
    position : float
        The pressure sensor's position x from the valve end [m], 0 <= x <= L.
    k1, k2 : float
        The reflection (damping) coefficients, in (0, 1) (Table 8.2: 0.92).
    c0 : float
        The speed of sound [m/s] (Table 8.2: 343.4).
    modes : int
        How many modes to list.
    points : int
        Frequencies of the response over 1-500 Hz, log-spaced, in ``response`` (0: none).
    crossover : float, optional
        The PI crossover of the pressure loop [Hz] (``None``: the highest that keeps 6 dB gain
        margin without the filter).
    traces : bool
        Include the step responses (every 1 ms) and the error spectrum (``step_response``,
        ``error_spectrum``; ``None`` otherwise).

    Returns
    -------
    dict
        The record of ``nmp wave --json``.

    Examples
    --------
    >>> import nmp
    >>> [round(x, 1) for x in nmp.wave(length=2.2, position=0.22)["peak_removal_db"]]
    [36.7, 41.4, 42.1]
    """
    return _t.cast(records.WaveReport, _nmp.run_study("wave", **_request(locals())))


def pneumatic(
    delay: float = 10e-3, velocity: float = 0.1, disturbance: float = 1e4, traces: bool = False
) -> records.PneumaticReport:
    """The pneumatic scan stage of Chapter 7 with its three configurations (Tables 7.1-7.3),
    their scans and the steady offset under a constant input disturbance (``nmp pneumatic``).

    Parameters
    ----------
    delay : float
        The delay from valve command to pressure [s] (Fig. 7.4: about 10 ms): the valve
        low-pass of (8.29) plus a pure delay making up the rest.
    velocity : float
        The scan velocity [m/s].
    disturbance : float
        The constant input disturbance of the offset test [Pa/s] (a leak of 10 kPa/s).
    traces : bool
        Include each scan's traces (every 5 ms) as ``scan[name]["traces"]``.

    Returns
    -------
    dict
        The record of ``nmp pneumatic --json``.
    """
    return _t.cast(records.PneumaticReport, _nmp.run_study("pneumatic", **_request(locals())))


def tables(
    plant: _t.Optional[_PlantLike] = None,
    traj: _TrajLike = None,
    ts: float = DEFAULT_TS,
    controller: _ControllerLike = None,
) -> records.TablesReport:
    """Chapter 9's comparison, Tables 9.1-9.3, computed on one plant beside the
    dissertation's figures (``nmp tables``).

    Parameters
    ----------
    plant : Plant, str, os.PathLike, transfer function or None
        The plant (``None``: ``"stage-case8"``); it needs an unstable zero, for τ.
    {traj}
    ts : float
        The sampling period [s].
    controller : dict, str, os.PathLike or None
        The feedback controller, as in :func:`simulate` (``None``: the automatic PID at the
        default phase margin).

    Returns
    -------
    dict
        The record of ``nmp tables --json``.
    """
    return _t.cast(records.TablesReport, _nmp.run_study("tables", **_request(locals())))


def cases(ts: float = DEFAULT_TS) -> records.CasesReport:
    """Section 2.5's eight zero placements of the stage with PPTC on the default step: the
    preview, preactuation and postactuation each needs (``nmp cases``).

    Parameters
    ----------
    ts : float
        The sampling period [s].

    Returns
    -------
    dict
        The record of ``nmp cases --json``.
    """
    return _t.cast(records.CasesReport, _nmp.run_study("cases", **_request(locals())))


_Path = _t.Union[str, _os.PathLike[str]]


def frf(
    data: _Path,
    input: str,
    output: str,
    period: _t.Optional[int] = None,
    skip: _t.Optional[int] = None,
    fs: _t.Optional[float] = None,
    lines: _t.Union[str, _t.Sequence[int], None] = None,
) -> records.FrfReport:
    """The frequency response of a periodic measurement (``nmp frf``; Section 2.6.2).

    Parameters
    ----------
    data : str or os.PathLike
        A CSV file with a header row (a time column ``t`` gives the sampling frequency).
    input, output : str
        The input and output columns.
    period : int, optional
        Samples per period (default: detected from the input).
    skip : int, optional
        Periods left out at the start, the transient (default 1).
    fs : float, optional
        The sampling frequency [Hz] (default: from the column ``t``).
    lines : sequence of int or str, optional
        The excited lines as DFT indices (default: found from the input spectrum); a str is
        the CLI's comma-separated ``--lines`` (``"3,5,7"``).

    Returns
    -------
    dict
        The record of ``nmp frf --json``.

    Examples
    --------
    >>> import nmp
    >>> g = nmp.frf("crates/nmp-cli/tests/data/multisine_a_4periods.csv", "iq", "theta_load")
    >>> len(g["lines"]), g["periods"], g["period_samples"]
    (240, 3, 2500)
    """
    return _t.cast(records.FrfReport, _nmp.run_study("frf", **_request(locals())))


def fit(
    data: _t.Optional[_Path] = None,
    input: _t.Optional[str] = None,
    output: _t.Optional[str] = None,
    frf: _t.Optional[_Path] = None,
    integrators: _t.Union[int, str] = "auto",
    order: _t.Union[int, str] = "auto",
    zeros: _t.Optional[int] = None,
    max_order: int = 6,
    delay: _t.Union[float, str] = "auto",
    ts: float = DEFAULT_TS,
    band: _t.Union[_t.Tuple[float, float], str, None] = None,
    weights: str = "total",
    validate: _t.Optional[_Path] = None,
    period: _t.Optional[int] = None,
    skip: _t.Optional[int] = None,
    fs: _t.Optional[float] = None,
    lines: _t.Union[str, _t.Sequence[int], None] = None,
    out: _t.Optional[_Path] = None,
) -> records.FitReport:
    """A model fitted to a measured frequency response (``nmp fit``).

    With no option the fit decides everything from the data: the integrators from the slope
    and phase of the lowest lines, the order and the delay on held-out lines, every root but
    the integrators within ``band``, no near-cancelling pairs.

    Parameters
    ----------
    data, input, output : optional
        A measurement and its columns, as in :func:`frf` (or give ``frf``).
    frf : str or os.PathLike, optional
        A measured FRF instead: the CSV of ``nmp frf --out`` or the JSON of ``nmp frf --json``.
    integrators : int or str
        Poles at the origin, or ``"auto"`` (with one fewer and a real pole, the viscous rigid
        body, as a candidate beside them).
    order : int or str
        Poles besides the integrators, or ``"auto"`` (chosen on held-out lines).
    zeros : int, optional
        Zeros (default: every count up to the poles is tried).
    max_order : int
        The largest number of poles (besides the integrators) ``order="auto"`` tries, >= 1.
    delay : float or str
        The input delay: ``"auto"`` (fitted where the held-out lines ask for one),
        ``"fitted"`` (always, >= 0), ``"samples"`` (fitted as whole samples of ``ts``) or
        seconds (0: none).
    ts : float
        The sampling period [s] of ``delay="samples"``.
    band : (float, float) or str, optional
        The band [Hz] every root but the integrators must lie in (default: from 1/20 of the
        lowest line to 4 times the highest), or the CLI's ``"FROM_HZ:TO_HZ"``.
    weights : str
        ``"total"`` (the spread over periods and the nonlinear distortion), ``"spread"`` or
        ``"uniform"``.
    validate : str or os.PathLike, optional
        A second measurement with the same columns (or a second FRF file, with ``frf``): the
        record's ``validation`` gives the chosen model's errors on its lines.
    period, skip, fs, lines : optional
        As in :func:`frf`.
    out : str or os.PathLike, optional
        Write the model there as a plant file (TOML), the one ``nmp fit --out`` writes: it
        loads with :func:`plant` and carries the measured ``[uncertainty]`` that
        ``robust(perturb="fit")`` draws from. Written to a temporary file in the same directory
        and renamed, after the fit: a path that cannot be written raises ``ValueError`` with
        the path and the reason and leaves nothing.

    Returns
    -------
    dict
        The record of ``nmp fit --json``: ``model`` (with ``roots``), ``fit`` (with
        ``holdout_median_relative_error``), ``uncertainty``, ``band``, ``candidates``, ...

    Raises
    ------
    ValueError
        Bad settings (``max_order=0``, ``order="many"``) or data, an ``out`` that cannot be
        written.

    Examples
    --------
    >>> import nmp
    >>> f = nmp.fit("crates/nmp-cli/tests/data/multisine_a_4periods.csv", "iq", "theta_load")
    >>> [(r["kind"], round(r["hz"], 2)) for r in f["model"]["roots"]]
    [('integrator', 0.0), ('real_pole', 2.05), ('complex_pole', 76.25)]
    >>> round(f["fit"]["holdout_median_relative_error"], 3)
    0.108
    """
    kw = _request(locals())
    for key in ("integrators", "order", "delay"):
        kw[key] = str(kw[key])
    if kw.get("band") is not None and not isinstance(kw["band"], str):
        kw["band"] = [float(x) for x in kw["band"]]
    for key in ("validate", "out"):
        if isinstance(kw.get(key), _os.PathLike):
            kw[key] = _os.fspath(kw[key])
    return _t.cast(records.FitReport, _nmp.fit(**kw))


# one description of `traj` in every docstring that takes one; the default method lists from
# the library
_FILL = {
    "{traj}": _TRAJ_DOC,
    "{sweep_methods}": ", ".join(f"``{m}``" for m in _nmp.SWEEP_METHODS),
    "{robust_methods}": ", ".join(f"``{m}``" for m in _nmp.ROBUST_METHODS),
}
for _f in (design, simulate, compare, advise, sweep, robust, mrff, tables):
    for _key, _text in _FILL.items():
        _f.__doc__ = (_f.__doc__ or "").replace(_key, _text)
del _f, _key, _text, _FILL
