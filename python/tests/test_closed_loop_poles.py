"""The automatic feedback's stability verdict checked in 60-digit arithmetic
(scripts/clpoles.py): the loop the CLI designs and exports is stable by the closed-loop poles of
the plant's own continuous model, sampled and closed independently of the library's
realizations. The plants: the dissertation's stage-case8, the 12th-order stage whose PID design
changed when the controller came to be judged on its sections, and the order-6 plant of three
lightly damped modes near 1 Hz on which the design refused before (issue 24)."""

import importlib.util
import json
import math

import pytest

from conftest import ROOT

mp = pytest.importorskip("mpmath")

spec = importlib.util.spec_from_file_location("clpoles", ROOT / "scripts" / "clpoles.py")
clpoles = importlib.util.module_from_spec(spec)
spec.loader.exec_module(clpoles)


def order6(tmp_path):
    """The order-6 plant of feedback_properties' named test, as a plant file."""
    poles = []
    for hz in (10**0.07579032174163042, 10**0.05743401540822008, 1.0):
        w, z = 2 * math.pi * hz, 0.003
        poles += [[-z * w, w * math.sqrt(1 - z * z)], [-z * w, -w * math.sqrt(1 - z * z)]]
    path = tmp_path / "order6.toml"
    path.write_text(
        f"zeros = [{10**1.5!r}]\npoles = {json.dumps(poles)}\ngain = 1.0\n"
    )
    return str(path)


@pytest.mark.parametrize("plant", ["stage-case8", "order12", "order6"])
def test_the_designed_loop_is_stable_in_60_digits(cli, tmp_path, plant):
    spec_ = order6(tmp_path) if plant == "order6" else plant
    code, out, err = cli("plant", "--plant", spec_, "--json")
    assert code == 0, err
    model = json.loads(out)["continuous"]
    code, _, err = cli(
        "export", "--plant", spec_, "--method", "pptc", "--out", str(tmp_path / "d")
    )
    assert code == 0, err
    design = json.loads((tmp_path / "d" / "design.json").read_text())
    assert design["feedback"]["sections"], "no feedback designed"
    m = clpoles.largest_pole(model, design)
    assert m < 1, f"{plant}: a closed-loop pole at |z| = {mp.nstr(m, 12)}"


def test_the_check_tells_an_unstable_loop(cli, tmp_path):
    """The same loop with the controller's sign flipped (positive feedback): unstable."""
    code, out, err = cli("plant", "--plant", "stage-case8", "--json")
    assert code == 0, err
    model = json.loads(out)["continuous"]
    code, _, err = cli(
        "export", "--plant", "stage-case8", "--method", "pptc", "--out", str(tmp_path / "d")
    )
    assert code == 0, err
    design = json.loads((tmp_path / "d" / "design.json").read_text())
    first = design["feedback"]["sections"][0]
    design["feedback"]["sections"][0] = [-v for v in first[:3]] + first[3:]
    assert clpoles.largest_pole(model, design) > 1
