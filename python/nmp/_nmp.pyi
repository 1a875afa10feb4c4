"""Type stubs of the compiled core `nmp._nmp` (see `crates/nmp-py/src/lib.rs`)."""

from os import PathLike
from typing import Any, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str
DEFAULT_TS: float
DEFAULT_MAX_SECONDS: float
DEFAULT_TRAJ: str
DEFAULT_PHASE_MARGIN_DEG: float
SWEEP_METHODS: list[str]
ROBUST_METHODS: list[str]

Record = dict[str, Any]
FloatArray = npt.NDArray[np.float64]
ComplexArray = npt.NDArray[np.complex128]
PlantLike = Union["Plant", str]
TrajLike = Union["Reference", str, None]
ControllerLike = Union[dict[str, Any], str, PathLike[str], None]

class InfeasibleError(ValueError):
    """No input meets the constraints."""

class Plant:
    """A continuous-time plant G(s), optionally with an input delay."""

    @staticmethod
    def from_spec(spec: str) -> Plant: ...
    @staticmethod
    def from_tf(num: Sequence[float], den: Sequence[float], name: str = "tf") -> Plant: ...
    @staticmethod
    def from_zpk(
        zeros: Sequence[complex], poles: Sequence[complex], gain: float, name: str = "zpk"
    ) -> Plant: ...
    def with_delay(self, delay: float) -> Plant: ...
    @property
    def name(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def order(self) -> int: ...
    @property
    def delay(self) -> float: ...
    @property
    def num(self) -> FloatArray:
        """Numerator, descending powers of s."""
    @property
    def den(self) -> FloatArray:
        """Denominator, descending powers of s."""
    @property
    def zeros(self) -> ComplexArray: ...
    @property
    def poles(self) -> ComplexArray: ...
    @property
    def gain(self) -> float: ...
    def c2d(self, ts: float) -> Record:
        """ZOH model: ts, num, den (float64 arrays), zeros, poles (complex128), gain."""
    def discrete_zeros(self, ts: float) -> list[Record]:
        """Each zero of the ZOH model: z [re, im], kind ('intrinsic' with 'continuous', or
        'discretization'), unstable."""
    def freqresp(self, omega: Sequence[float], ts: Optional[float] = None) -> ComplexArray:
        """G(jω), or with ts the ZOH model's G_d(e^{jωT})."""

class Reference:
    """A reference r(t): the polynomial step or piecewise polynomials."""

    @staticmethod
    def from_spec(spec: str) -> Reference: ...
    @staticmethod
    def step(
        height: float = 1.6e-3, duration: float = 0.05, degree: int = 15, start: float = 0.0
    ) -> Reference: ...
    @staticmethod
    def piecewise(knots: Sequence[float], pieces: Sequence[Sequence[float]]) -> Reference:
        """Piece i on [knots[i], knots[i+1]), ascending coefficients in t - knots[i]."""
    @property
    def spec(self) -> str: ...
    @property
    def start(self) -> float: ...
    @property
    def end(self) -> float: ...
    @property
    def final_value(self) -> float: ...
    @property
    def degree(self) -> int: ...
    def eval(self, t: Sequence[float], derivative: int = 0) -> FloatArray: ...

# The functions of the studies take the keys of their request as keyword arguments
# (`nmp::study::request`: DesignRequest, SimulateRequest, ExportRequest and the requests of the
# studies, `nmp::study::Study`); the typed signatures are those of the `nmp` package's wrappers.
# Each value is checked against its request field first: the wrong type is a TypeError naming
# the keyword, a negative count a ValueError, a str where a list is expected the CLI's list
# ("zpetc,pptc").
def design(**request: Any) -> Record: ...
def simulate(**request: Any) -> Record: ...
def export(**request: Any) -> Record:
    """`design` (the record of `design.json`) and `header` (`nmp_design.h`'s text)."""

def run_study(name: str, /, **request: Any) -> Record:
    """The record of `nmp NAME --json` of the study `name` ("compare", "robust", any of
    `nmp::for_each_study!`); a name that is no study's is a ValueError naming the studies."""

# each study is also `_nmp.NAME`, `run_study` bound to its name (functools.partial), but for
# `simulate` and `fit`, whose own functions return more than the record; the package calls
# `run_study`, so those names are left out of these stubs (no list of the studies to keep)

def learn_from_trial(**request: Any) -> dict[str, Any]: ...
def request_defaults(study: str) -> Record:
    """The keys and default values of a study's request (a name of `run_study`, "design" or
    "export"); a name that is no study's is a ValueError."""

def fit(*, out: Union[str, PathLike[str], None] = None, **request: Any) -> Record:
    """The record of `nmp fit --json`; with `out`, the model also written there as the plant
    file of `nmp fit --out` (atomically; a path that cannot be written is a ValueError)."""

def methods() -> list[tuple[str, str]]: ...
def plants() -> list[tuple[str, str]]: ...
def _panic_for_tests() -> None: ...
