"""What a new user of the package runs into first (issue 25, "Python, tried as a new user
would"): each test is one of the ten findings."""

import inspect
import math
import os
import pathlib
import pydoc
import re
import typing

import numpy as np
import pytest

import nmp
from conftest import ROOT, cli_path

NAN = float("nan")

# the public functions written in Python (the rest come from the compiled core)
WRAPPERS = [
    "plant", "step", "design", "simulate", "compare", "advise", "sweep", "robust", "mrff", "wave",
    "pneumatic", "tables", "cases", "frf", "fit", "learn",
]
# those that take a plant
WITH_PLANT = ["design", "simulate", "compare", "advise", "sweep", "robust", "mrff", "tables"]


def _cli_message(cli, *args):
    code, _, err = cli(*args)
    assert code == 2, err
    line = err.strip().splitlines()[-1]
    assert line.startswith("nmp: "), err
    return line[len("nmp: "):]


# 1. ------------------------------------------------------------------------------------------


def test_eval_at_nan_gives_nan_and_no_panic():
    for r in (nmp.step(), nmp.Reference.piecewise([0.0, 1.0, 2.0], [[0.0, 1.0], [1.0]])):
        for k in (0, 1, 3):
            v = r.eval([NAN, 0.5, NAN], k)
            assert math.isnan(v[0]) and math.isnan(v[2]), (r, k, v)
            assert np.isfinite(v[1]), (r, k, v)
    # the infinities lie outside the motion
    assert list(nmp.step().eval([-math.inf, math.inf])) == [0.0, 1.6e-3]


# 2. ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", WITH_PLANT)
def test_the_plant_keyword_is_plant(name):
    params = inspect.signature(getattr(nmp, name)).parameters
    assert "plant" in params and "plant_" not in params, list(params)
    assert list(params)[0] == "plant"


def test_plant_by_keyword_designs_and_simulates():
    d = nmp.design(plant="stage-case8", method="pptc")
    assert d["method"] == "pptc"
    s = nmp.simulate(plant="stage-case8", method="zpetc", true_plant="stage-case6")
    assert s["metrics"]["max_error_samples"] > 0
    assert nmp.mrff(plant="stage-case8")["realizations"]


# 3. ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("bound", ["umax", "umin", "ymax", "emax"])
def test_a_nan_bound_is_named_as_given(cli, bound):
    with pytest.raises(ValueError) as e:
        nmp.design("stage-case8", "mintime", **{bound: NAN})
    assert f"the bound {bound} must be finite" in str(e.value)
    # the CLI says the same (the library's message)
    assert str(e.value) == _cli_message(
        cli, "design", "--plant", "stage-case8", "--method", "mintime", f"--{bound}", "NaN"
    )


# 4. ------------------------------------------------------------------------------------------


def test_pptc_at_a_too_long_period_is_told_to_sample_faster(cli):
    # a 5 s move: the periods have samples within the motion (a period longer than the move is
    # refused as such first)
    move = "step:duration=5"
    with pytest.raises(ValueError) as e:
        nmp.design("stage-case8", "pptc", ts=1.0, traj=move)
    msg = str(e.value)
    assert "every mode above the Nyquist frequency" in msg, msg
    assert "use a shorter sampling period" in msg, msg
    assert "longer sampling period" not in msg, msg
    assert msg == _cli_message(cli, "design", "--plant", "stage-case8", "--method", "pptc",
                               "--ts", "1.0", "--traj", move)
    # and the advice holds: a shorter period designs
    assert nmp.design("stage-case8", "pptc", ts=0.1, traj=move)["method"] == "pptc"


# 5. ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("samples", [-1, 0])
def test_a_sample_count_below_one_is_a_value_error(samples):
    with pytest.raises(ValueError, match="needs at least one sample") as e:
        nmp.robust(perturb="wn=3%", samples=samples, methods=["pptc"])
    assert type(e.value) is ValueError


# 6. ------------------------------------------------------------------------------------------


def test_sweeping_an_integrators_natural_frequency_is_refused(cli):
    double_integrator = nmp.Plant.from_tf([1.0], [1.0, 0.0, 0.0], "di")
    with pytest.raises(ValueError) as e:
        nmp.robust(double_integrator, sweep="pole1.wn:-10%:10%:3", methods=["pptc"])
    msg = str(e.value)
    assert "pole 1 lies at the origin" in msg and "no natural frequency" in msg, msg
    assert "no pole off the origin" in msg, msg
    # ch6's integrator is its pole 1: refused by the CLI too (exit 2), pole 2 named instead
    with pytest.raises(ValueError) as e:
        nmp.robust("ch6", sweep="pole1.wn:-10%:10%:3", methods=["pptc"])
    assert "the first pole with one is pole2" in str(e.value)
    assert str(e.value) == _cli_message(cli, "robust", "--plant", "ch6", "--methods", "pptc",
                                        "--sweep", "pole1.wn:-10%:10%:3")


# 7. ------------------------------------------------------------------------------------------


def test_a_loop_without_gain_crossover_is_not_called_poorly_damped():
    fb = nmp.simulate("stage-case8", "pptc", controller={"pid": {"kp": -5000.0}})["metrics"][
        "feedback"
    ]
    assert fb["phase_margin_deg"] is None
    notes = " ".join(fb["notes"])
    assert "no phase margin" in notes and "stays under 1 (0 dB)" in notes, notes
    assert "poorly damped" not in notes and "undefined" not in notes, notes


# 8. ------------------------------------------------------------------------------------------


def test_help_of_simulate_explains_every_keyword():
    text = pydoc.render_doc(nmp.simulate, renderer=pydoc.plaintext)
    for name in inspect.signature(nmp.simulate).parameters:
        if name != "limits":
            assert re.search(rf"^\s+{name} :", text, re.M), f"{name} is not described"
    # the traj spec, until, true_plant and max_samples say what they are
    assert "step[:height=" in text
    assert "after the end of the motion" in text
    assert "The plant actually driven" in text
    assert "refused with their count" in text


@pytest.mark.parametrize("name", WRAPPERS)
def test_public_functions_are_annotated_and_documented(name):
    f = getattr(nmp, name)
    sig = inspect.signature(f)
    assert sig.return_annotation is not inspect.Signature.empty, name
    for p in sig.parameters.values():
        assert p.annotation is not inspect.Parameter.empty, f"{name}({p.name})"
    typing.get_type_hints(f)  # the annotations resolve
    doc = f.__doc__ or ""
    assert "Parameters\n    ----------" in doc and "Returns\n    -------" in doc, name
    assert "{traj}" not in doc, name


def test_the_namespace_holds_the_api_only():
    public = {n for n in dir(nmp) if not n.startswith("_")}
    assert "os" not in public and "annotations" not in public
    assert public == set(nmp.__all__), public ^ set(nmp.__all__)
    assert (pathlib.Path(nmp.__file__).parent / "py.typed").exists()


# 9. ------------------------------------------------------------------------------------------


def test_the_cli_is_looked_for_in_cargos_target_directory(tmp_path):
    exe = "nmp.exe" if os.name == "nt" else "nmp"
    assert cli_path({}) == ROOT / "target" / "release" / exe
    assert cli_path({"CARGO_TARGET_DIR": str(tmp_path)}) == tmp_path / "release" / exe
    assert cli_path({"CARGO_TARGET_DIR": "elsewhere"}) == ROOT / "elsewhere" / "release" / exe
    assert cli_path({"CARGO_TARGET_DIR": str(tmp_path), "NMP_BIN": "/bin/nmp"}) == pathlib.Path(
        "/bin/nmp"
    )


def _python_page():
    """The docs' Python page (the README's Python section moved there, issue 29)."""
    return (ROOT / "docs" / "src" / "howto" / "python.md").read_text(encoding="utf-8")


def test_the_python_page_says_how_to_run_the_python_tests():
    section = _python_page()
    assert "python -m pytest" in section and "python/tests" in section
    assert "CARGO_TARGET_DIR" in section


# 10. -----------------------------------------------------------------------------------------


def test_the_feedback_on_the_nominal_error_is_documented_and_holds():
    for doc in (nmp.simulate.__doc__, nmp.__doc__, _python_page()):
        assert "y_nominal - y" in doc
    assert "u_fb" in nmp.simulate.__doc__ and "zero" in nmp.simulate.__doc__
    # as documented: no feedback input on the nominal plant, some on another one
    nominal = nmp.simulate("stage-case8", "zpetc")["trace"]["u_fb"]
    assert np.max(np.abs(nominal)) == 0.0
    other = nmp.simulate("stage-case8", "zpetc", true_plant="stage-case6")["trace"]["u_fb"]
    assert np.max(np.abs(other)) > 0.0


# issue 25: a default is written once, in the library's request ---------------------------------


@pytest.mark.parametrize(
    "study",
    [
        "design", "simulate", "compare", "advise", "sweep", "robust", "mrff", "wave", "pneumatic",
        "tables", "cases", "frf", "fit", "learn",
    ],
)
def test_the_signatures_defaults_are_the_requests(study):
    import inspect

    from nmp import _nmp

    defaults = _nmp.request_defaults(study)
    params = inspect.signature(getattr(nmp, study)).parameters
    checked = 0
    for name, p in params.items():
        if p.kind is p.VAR_KEYWORD:
            continue
        if (study, name) == ("fit", "out"):
            # the file the wrapper writes (as the CLI's --out), not a setting of the study
            continue
        # every parameter of the wrapper, required or not, is a key of the request
        assert name in defaults, f"{study}({name}=...) is not a key of its request"
        checked += 1
        if p.default is inspect.Parameter.empty or p.default is None:
            # required, or None passed as absent: the request's own default
            continue
        want = defaults[name]
        if isinstance(want, list):
            want = tuple(want)
        assert p.default == want, f"{study}({name}={p.default!r}): the request says {want!r}"
    assert checked >= 1


def test_an_unknown_keyword_names_the_keys_the_study_takes():
    with pytest.raises(TypeError, match="unexpected keyword argument 'umaxx'.*umax"):
        nmp.design("stage-case8", "pptc", umaxx=1.0)


def test_a_value_of_the_wrong_kind_is_a_value_error():
    with pytest.raises(ValueError):
        nmp.robust(perturb="wn=3%", seed=-1)


def test_messages_name_the_keyword_not_the_cli_flag(cli):
    with pytest.raises(ValueError) as e:
        nmp.simulate("stage-case8", "pptc", until=0.01)
    msg = str(e.value)
    assert msg.startswith("until must be after the end of the motion"), msg
    assert "--" not in msg
    cli_msg = _cli_message(cli, "simulate", "--plant", "stage-case8", "--method", "pptc",
                           "--until", "0.01")
    assert cli_msg == "--" + msg


def test_a_keyword_added_to_a_request_reaches_python_without_a_binding():
    # `substeps` is one field of SimulateRequest and one flag of `nmp simulate`
    fine = nmp.simulate("stage-case8", "zpetc", substeps=5)
    n = len(fine["trace"]["t"])
    assert len(fine["intersample"]["t"]) == 5 * (n - 1) + 1 or len(fine["intersample"]["t"]) == 5 * n
    with pytest.raises(ValueError, match="substeps must be a whole number from 1 to 1000"):
        nmp.simulate("stage-case8", "zpetc", substeps=0)


# issue 28: the export for a C controller ---------------------------------------------------------


def test_export_gives_the_cli_s_files(cli, tmp_path):
    import json

    from nmp import _nmp

    got = nmp.export("stage-case8", "pptc", out=tmp_path / "py")
    code, _, err = cli(
        "export", "--plant", "stage-case8", "--method", "pptc", "--out", str(tmp_path / "cli")
    )
    assert code == 0, err
    assert (tmp_path / "py" / "nmp_design.h").read_text() == (
        tmp_path / "cli" / "nmp_design.h"
    ).read_text()
    assert json.loads((tmp_path / "py" / "design.json").read_text()) == json.loads(
        (tmp_path / "cli" / "design.json").read_text()
    )
    assert got["design"]["run"]["samples"] == len(got["design"]["run"]["reference"])
    assert "NMP_DESIGN_INIT" in got["header"]
    with pytest.raises(ValueError, match="no feedforward table"):
        nmp.export("stage-case8", "fb-only", out=tmp_path / "none")
    assert not (tmp_path / "none").exists()
    defaults = _nmp.request_defaults("export")
    assert "controller" in defaults and "out" not in defaults
