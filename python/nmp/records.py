"""The records the studies return, as ``TypedDict``\\ s: the keys of the CLI's ``--json``
contracts (the reports of ``nmp::study::request`` serialized), for type checkers and editors.

The tests check every key of these against the records the library returns, so a key added to
a report in Rust and not here (or the other way round) fails them.
"""

import typing as _t

# `total=True`: every key is present (a key the JSON may hold as null is Optional)


class _AutomaticFeedback(_t.TypedDict, total=False):
    """The key of the automatic PID's feedback only (absent for a user's controller)."""

    # the margin that bounds the PID's gain: "phase" or "gain"
    binding_margin: str


class FeedbackSummary(_AutomaticFeedback):
    """The feedback of ``simulate`` (``metrics["feedback"]``)."""

    phase_margin_deg: _t.Optional[float]
    gain_margin_db: _t.Optional[float]
    gain_crossover_hz: _t.Optional[float]
    phase_crossover_hz: _t.Optional[float]
    target_phase_margin_deg: _t.Optional[float]
    margins_met: bool
    source: str
    shape: _t.Optional[_t.Dict[str, float]]
    notes: _t.List[str]


class FeedbackSections(_AutomaticFeedback):
    """The feedback of ``compare``, with its second-order sections."""

    phase_margin_deg: _t.Optional[float]
    gain_margin_db: _t.Optional[float]
    gain_crossover_hz: _t.Optional[float]
    target_phase_margin_deg: _t.Optional[float]
    source: str
    notes: _t.List[str]
    sections: _t.List[_t.List[float]]


class MethodRecord(_t.TypedDict):
    """One designed method and the metrics of its run (each of ``compare``'s ``methods``)."""

    method: str
    ts: float
    frame_samples: int
    preactuation_time: float
    max_error_frames: float
    max_error_samples: float
    max_error_intersample: float
    max_error_after_preactuation: float
    max_abs_input: float
    max_abs_feedback: float
    lifted_condition_number: _t.Optional[float]
    lifted_condition_number_balanced: _t.Optional[float]
    max_error_between_frames: float
    max_error_after_motion: float
    rms_error_samples: float
    undershoot: float
    feasible: bool
    minimal_preactuation_time: _t.Optional[float]
    preview_samples: int
    shift: _t.Optional[float]
    notes: _t.List[str]


class SimulateMetrics(MethodRecord):
    """``simulate(...)["metrics"]``: the record of ``nmp simulate --json``."""

    feedback: FeedbackSummary
    plant: str
    traj: str


class Skipped(_t.TypedDict):
    """A method that does not apply, with the refusal's message."""

    method: str
    reason: str


class Ordering(_t.TypedDict):
    """Whether an ordering of the methods' errors holds."""

    holds: _t.Optional[bool]
    verdict: str


class CompareReport(_t.TypedDict):
    """The record of ``compare`` (``nmp compare --json``)."""

    plant: str
    traj: str
    ts: float
    methods: _t.List[MethodRecord]
    skipped: _t.List[Skipped]
    feedback: FeedbackSections
    table_2_2_ordering: Ordering
    table_3_1_ordering: Ordering
    finite_preactuation_time: float
    tau: _t.Optional[float]


class AdviseCandidate(_t.TypedDict):
    """One candidate of an advice."""

    method: str
    max_error: _t.Optional[float]
    peak_input: _t.Optional[float]
    preactuation_time: _t.Optional[float]
    meets_limits: bool
    refused: _t.Optional[str]


class AdviseReport(_t.TypedDict):
    """The record of ``advise`` (``nmp advise --json``)."""

    plant: str
    traj: str
    ts: float
    tau: _t.Optional[float]
    # "class" is a keyword: the functional form names it
    guide: str
    recommendation: _t.Optional[str]
    reason: str
    smallest_error: _t.Optional[str]
    candidates: _t.List[AdviseCandidate]


AdviseReport.__annotations__["class"] = str  # the budget's class in Chapter 9's guide


class SweepFit(_t.TypedDict):
    """Section 3.4's fit ``max_error ≈ exp(slope_per_tau · t_pa/τ + intercept)``."""

    slope_per_tau: float
    intercept: float
    points: int
    model: str


class SweepMethod(_t.TypedDict, total=False):
    """One method's points in a sweep (``fit`` for truncated PPTC only)."""

    method: str
    preactuation_time: _t.List[float]
    preactuation_tau: _t.List[_t.Optional[float]]
    max_error: _t.List[_t.Optional[float]]
    max_error_after_preactuation: _t.List[_t.Optional[float]]
    fit: SweepFit


class SweepReport(_t.TypedDict):
    """The record of ``sweep`` (``nmp sweep --json``)."""

    plant: str
    traj: str
    ts: float
    tau: _t.Optional[float]
    methods: _t.List[SweepMethod]


class Perturbation(_t.TypedDict):
    """The uncertainties of a robustness study."""

    spec: str
    gain: float
    wn: float
    zeta: float
    delay: _t.List[float]
    fit: bool
    distribution: str


class MethodRobustness(_t.TypedDict):
    """One method's distribution of the largest error over the perturbed plants."""

    method: str
    nominal: float
    median: float
    median_at_frames: float
    p90: float
    p99: float
    max: float
    unstable_fraction: float
    rms_feedback: float


class SensitivityCurve(_t.TypedDict):
    """One method's largest error along a sensitivity sweep."""

    method: str
    max_error: _t.List[_t.Optional[float]]
    rms_feedback: _t.List[_t.Optional[float]]


class Sensitivity(_t.TypedDict):
    """A sensitivity sweep of one parameter."""

    parameter: _t.Any
    values: _t.List[float]
    stable: _t.List[bool]
    curves: _t.List[SensitivityCurve]
    skipped: _t.List[Skipped]


class RobustReport(_t.TypedDict, total=False):
    """The record of ``robust`` (``nmp robust --json``; ``methods``, ``skipped`` and
    ``unstable_samples`` with ``perturb``, ``sweep`` with ``sweep``)."""

    plant: str
    traj: str
    ts: float
    samples: int
    seed: int
    perturb: Perturbation
    quantization: float
    noise: float
    methods: _t.List[MethodRobustness]
    skipped: _t.List[Skipped]
    unstable_samples: _t.List[int]
    fit_spread: _t.Dict[str, _t.Any]
    sweep: Sensitivity


# The records of the other studies, their top-level keys (nested parts as plain dicts and lists)

_Any = _t.Any


class MrffReport(_t.TypedDict):
    """The record of ``mrff`` (``nmp mrff --json``: the realizations and Table 6.1)."""

    plant: str
    ts: float
    realizations: _t.List[_t.Dict[str, _Any]]
    table_6_1: _t.List[_t.Dict[str, _Any]]
    modes: _t.List[_t.Dict[str, _Any]]


class TablesReport(_t.TypedDict):
    """The record of ``tables`` (``nmp tables --json``: Tables 9.1-9.3)."""

    plant: str
    traj: str
    ts: float
    tau: _t.Optional[float]
    note: str
    rows: _t.List[_t.Dict[str, _Any]]


class CasesReport(_t.TypedDict):
    """The record of ``cases`` (``nmp cases --json``: Section 2.5's zero placements)."""

    ts: float
    cases: _t.List[_t.Dict[str, _Any]]


class WaveReport(_t.TypedDict):
    """The record of ``wave`` (``nmp wave --json``: Chapter 8's model and filter)."""

    length: float
    position: float
    params: _t.Dict[str, _Any]
    transport_delay_s: float
    resonances_hz: _t.List[float]
    modes: _t.List[_t.Dict[str, _Any]]
    mode_attenuation_db: _Any
    peak_removal: _Any
    peak_removal_db: _Any
    pressure_loop: _t.Dict[str, _Any]
    wcf_target: _Any
    wcf_max_gain_error_db: float
    wcf_max_phase_error_deg: float
    dissertation: _t.Dict[str, _Any]
    response: _Any
    step_response: _Any
    error_spectrum: _Any


class FrfReport(_t.TypedDict):
    """The record of ``frf`` (``nmp frf --json``: the measured frequency response)."""

    fs: float
    period_samples: int
    period_detected: bool
    periods: int
    skipped_periods: int
    lines_detected: bool
    lines: _t.List[_t.Dict[str, _Any]]
    spectrum: _Any


class FitReport(_t.TypedDict):
    """The record of ``fit`` (``nmp fit --json``: the fitted model and its validation)."""

    model: _t.Dict[str, _Any]
    integrators: int
    relative_degree: int
    fit: _t.Dict[str, _Any]
    validation: _t.Optional[_t.Dict[str, float]]
    uncertainty: _t.List[_t.Dict[str, float]]
    uncertainty_quantile: float
    band: _t.Dict[str, float]
    measured_band: _t.Dict[str, float]
    integrator_estimate: _t.Dict[str, _Any]
    weights: str
    weights_from: _t.Optional[_t.Dict[str, _Any]]
    criterion: _Any
    candidates: _t.List[_t.Dict[str, _Any]]
    resonances: _t.List[_t.Dict[str, _Any]]
    antiresonances: _t.List[_t.Dict[str, _Any]]
    unstable_zeros: _t.List[_Any]
    lines: int
    notes: _t.List[str]


class PneumaticReport(_t.TypedDict):
    """The record of ``pneumatic`` (``nmp pneumatic --json``: Chapter 7's scan stage)."""

    params: _t.Dict[str, _Any]
    controllers: _Any
    design_notes: _t.List[str]
    pressure_loop: _t.Dict[str, _Any]
    position_loop: _t.Dict[str, _Any]
    disturbance_offset: _t.Dict[str, _Any]
    valve_step: _t.Dict[str, _Any]
    scan_spec: _t.Dict[str, _Any]
    scan: _Any
    dissertation: _t.Dict[str, _Any]


class LearnTrial(_t.TypedDict):
    """One trial of ``learn`` over the plants."""

    trial: int
    median_max_error: float
    p90_max_error: float
    max_max_error: float
    median_max_error_intersample: float
    median_rms_error: float
    max_abs_input: float


class LearnReport(_t.TypedDict):
    """The record of ``learn`` (``nmp learn --json``)."""

    plant: str
    method: str
    traj: str
    ts: float
    trial_samples: int
    trial_start: float
    trials: _t.List[LearnTrial]
    monotone_fraction: float
    diverged_fraction: float
    unstable_fraction: float
    contraction: float
    contraction_hz: float
    notes: _t.List[str]
    samples: int
    seed: int
    law: str
    weights: _t.Dict[str, float]
    noise: float
    quantization: float
