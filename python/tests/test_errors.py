"""Exceptions: the library's messages, the infeasible class, internal failures, and no panic
reaching the interpreter."""

import os
import pathlib
import threading
import time
import _thread

import numpy as np
import pytest

import nmp
from nmp import _nmp

from conftest import ROOT


def _cli_message(cli, *args):
    code, _, err = cli(*args)
    assert code == 2
    line = err.strip().splitlines()[-1]
    assert line.startswith("nmp: ")
    return line[len("nmp: "):]


def test_a_bad_plant_raises_value_error_with_the_cli_message(cli):
    msg = _cli_message(cli, "plant", "--plant", "stage-case9")
    with pytest.raises(ValueError) as e:
        nmp.plant("stage-case9")
    assert str(e.value) == msg
    with pytest.raises(ValueError) as e:
        nmp.design("gantry:lm=oops", "pptc")
    assert str(e.value) == _cli_message(cli, "design", "--plant", "gantry:lm=oops", "--method", "pptc")


def test_a_bad_method_raises_value_error_with_the_cli_message(cli):
    msg = _cli_message(cli, "simulate", "--plant", "stage-case8", "--method", "nope")
    with pytest.raises(ValueError) as e:
        nmp.simulate("stage-case8", "nope")
    assert str(e.value) == msg


def test_a_reducible_transfer_function_is_a_value_error():
    with pytest.raises(ValueError, match="common|cancel"):
        nmp.Plant.from_tf([1.0, 1.0], [1.0, 3.0, 2.0])


def test_infeasible_bounds_raise_infeasible_error(cli):
    msg = _cli_message(cli, "simulate", "--plant", "stage-case8", "--method", "mintime", "--umax", "20")
    assert issubclass(nmp.InfeasibleError, ValueError)
    with pytest.raises(nmp.InfeasibleError) as e:
        nmp.simulate("stage-case8", "mintime", umax=20)
    assert str(e.value) == msg


def test_unknown_limits_are_type_errors():
    with pytest.raises(TypeError, match="umaxx"):
        nmp.design("stage-case8", "pptc", umaxx=3)


def test_a_panic_becomes_runtime_error_and_the_interpreter_goes_on():
    with pytest.raises(RuntimeError, match="panic raised on purpose"):
        nmp._nmp._panic_for_tests()
    assert nmp.plant("stage-case8").order == 5


def test_ctrl_c_interrupts_a_comparison():
    import signal

    # a process started in the background by a shell without job control inherits SIGINT
    # ignored, and interrupt_main then does nothing: give Python's own handler back
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        _interrupt_a_study()
    finally:
        signal.signal(signal.SIGINT, previous)


def _interrupt_a_study():
    threading.Timer(0.3, _thread.interrupt_main).start()
    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        # seconds of work (a sweep now takes 0.4 s, too close to the timer's 0.3 s; these
        # 4000 plants take about 2 s on an idle 2-core machine); the worker finishes it in
        # the background
        nmp.robust(perturb="wn=3%", samples=4000)
    assert time.monotonic() - t0 < 5.0


# issue 36, item 9: a keyword's value is checked against its request field, in the domain's words

DATA = pathlib.Path(ROOT) / "crates/nmp-cli/tests/data/multisine_a_4periods.csv"
CLI_COUNT = "a negative count: this takes a whole number >= 0"
STUDIES = [
    "design", "export", "simulate", "compare", "advise", "sweep", "robust", "mrff", "wave",
    "pneumatic", "tables", "cases", "frf", "fit", "learn",
]


def test_a_str_where_a_list_is_expected_is_the_cli_s_comma_list():
    one = nmp.compare(methods="pptc")
    assert [m["method"] for m in one["methods"]] == ["pptc"]
    assert one == nmp.compare(methods=["pptc"])
    both = nmp.compare(methods="zpetc, pptc")
    assert [m["method"] for m in both["methods"]] == ["zpetc", "pptc"]
    with pytest.raises(ValueError, match="methods is empty"):
        nmp.compare(methods=" , ")
    # the same for every list: the CLI's --lines, --band FROM_HZ:TO_HZ, --preactuation
    # FROM:TO:COUNT; each reaches the request's own checks as a list
    with pytest.raises(ValueError, match=f"lines = \\[3, -5\\]: {CLI_COUNT}"):
        nmp.frf(DATA, "iq", "theta_load", lines="3,-5")
    with pytest.raises(ValueError, match="needs 0 < FROM_HZ < TO_HZ"):
        nmp.fit(DATA, "iq", "theta_load", band="1000:0.5")
    with pytest.raises(ValueError, match=f"preactuation = \\[0.5, 8, -2\\]: {CLI_COUNT}"):
        nmp.sweep(preactuation="0.5:8:-2")
    # a list stays a list, a number where a list is expected is a type error
    with pytest.raises(TypeError, match="methods takes a list, got int 3"):
        nmp.compare(methods=3)  # type: ignore[arg-type]


def _bool_keys():
    for study in STUDIES:
        for key, default in _nmp.request_defaults(study).items():
            if isinstance(default, bool):
                yield study, key


@pytest.mark.parametrize("study,key", list(_bool_keys()))
@pytest.mark.parametrize("value", ["no", "True", 0, 1.0])
def test_every_bool_keyword_refuses_a_non_bool(study, key, value):
    with pytest.raises(TypeError, match=f"^{key} takes True or False \\(a bool\\)"):
        getattr(_nmp, study)(**{key: value})


def test_the_bool_keywords_are_the_known_ones():
    # the test above covers these (a bool added to a request is covered too)
    keys = {k for _, k in _bool_keys()}
    assert {"feedback", "wrong_error", "in_tau", "traces"} <= keys, keys


def test_simulate_with_feedback_no_is_a_type_error_and_a_numpy_bool_is_a_bool():
    with pytest.raises(TypeError, match="feedback takes True or False"):
        nmp.simulate("stage-case8", "zpetc", feedback="no")  # type: ignore[arg-type]
    off = nmp.simulate("stage-case8", "zpetc", true_plant="stage-case6", feedback=np.False_)
    assert np.max(np.abs(off["trace"]["u_fb"])) == 0.0
    on = nmp.simulate("stage-case8", "zpetc", true_plant="stage-case6", feedback=np.True_)
    assert np.max(np.abs(on["trace"]["u_fb"])) > 0.0


def _count_keys():
    """Every count of every request: the int defaults, and those whose default is None."""
    for study in STUDIES:
        defaults = _nmp.request_defaults(study)
        for key, default in defaults.items():
            if isinstance(default, int) and not isinstance(default, bool):
                yield study, key, -1
        for key in ("frame_samples", "period", "skip", "zeros"):
            if key in defaults:
                yield study, key, -1
        if "lines" in defaults:
            yield study, "lines", [3, -1]
    yield "sweep", "preactuation", (0.5, 8.0, -16)


@pytest.mark.parametrize("study,key,value", list(_count_keys()))
def test_every_negative_count_is_refused_in_the_cli_s_words(study, key, value):
    with pytest.raises(ValueError) as e:
        getattr(_nmp, study)(**{key: value})
    msg = str(e.value)
    if (study, key) == ("robust", "samples"):
        # the study's own words (at least one plant)
        assert "needs at least one sample" in msg, msg
    else:
        assert msg.startswith(f"{key} = ") and msg.endswith(CLI_COUNT), msg
    assert "OverflowError" not in msg and "unsigned" not in msg, msg


def test_the_cli_says_the_same_of_a_negative_count(cli):
    code, _, err = cli("learn", "--trials", "-1")
    assert code == 2 and CLI_COUNT in err, err
    with pytest.raises(ValueError, match=f"^trials = -1: {CLI_COUNT}$"):
        nmp.learn(trials=-1)
    code, _, err = cli("frf", "--data", str(DATA), "--input", "iq", "--output", "theta_load",
                       "--period", "-5")
    assert code == 2 and CLI_COUNT in err, err
    with pytest.raises(ValueError, match=f"^period = -5: {CLI_COUNT}$"):
        nmp.frf(DATA, "iq", "theta_load", period=-5)
    with pytest.raises(ValueError, match=f"^lines = \\[-1\\]: {CLI_COUNT}$"):
        nmp.frf(DATA, "iq", "theta_load", lines=[-1])


def test_a_count_of_the_wrong_type_is_a_type_error_naming_it():
    with pytest.raises(TypeError, match="^trials takes a whole number >= 0 \\(an int\\), got float 2.5"):
        nmp.learn(trials=2.5)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="^modes takes a whole number >= 0"):
        nmp.wave(modes=True)
    with pytest.raises(TypeError, match="^ts takes a number"):
        nmp.design("stage-case8", "pptc", ts="fast")  # type: ignore[arg-type]
    # numpy's ints are ints
    assert len(nmp.wave(modes=np.int64(2))["modes"]) == 2


def test_a_negative_derivative_order_is_a_value_error():
    r = nmp.step()
    with pytest.raises(ValueError, match="derivative order must be >= 0") as e:
        r.eval([0.0], -1)
    assert type(e.value) is ValueError
    with pytest.raises(ValueError, match="'degree' needs an odd whole number, got '-1'"):
        nmp.step(degree=-1)


def test_a_method_must_be_a_method_name():
    with pytest.raises(TypeError, match="^method takes a method name \\(a str\\).*pptc.*got int 3"):
        nmp.design("stage-case8", 3)  # type: ignore[arg-type]
    for f in (nmp.design, nmp.simulate, nmp.export):
        with pytest.raises(TypeError, match="^method is required: a method name.*zpetc.*pptc"):
            f("stage-case8", None)  # type: ignore[arg-type]


def test_an_export_directory_that_cannot_be_written_is_a_value_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    with pytest.raises(ValueError) as e:
        nmp.export("stage-case8", "pptc", out=blocker / "sub")
    assert str(blocker / "sub") in str(e.value) and "cannot create" in str(e.value)
    with pytest.raises(ValueError, match="exists and is not a directory"):
        nmp.export("stage-case8", "pptc", out=blocker)
    assert sorted(os.listdir(tmp_path)) == ["file"]  # no staging directory left
    if os.path.isdir("/proc/self"):
        with pytest.raises(ValueError, match="'/proc/x'.*No such file or directory"):
            nmp.export("stage-case8", "pptc", out="/proc/x")
    # into an existing directory: the files replaced, the others left alone
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "keep.txt").write_text("mine")
    nmp.export("stage-case8", "pptc", out=tmp_path / "out")
    assert sorted(os.listdir(tmp_path / "out")) == ["design.json", "keep.txt", "nmp_design.h"]
    assert sorted(os.listdir(tmp_path)) == ["file", "out"]


def test_fit_max_order_below_one_is_refused():
    with pytest.raises(ValueError, match="^max_order must be >= 1"):
        nmp.fit(DATA, "iq", "theta_load", max_order=0)
    with pytest.raises(ValueError, match=f"^max_order = -1: {CLI_COUNT}$"):
        nmp.fit(DATA, "iq", "theta_load", max_order=-1)


def test_fit_out_writes_the_cli_s_plant_file(cli, tmp_path):
    args = dict(integrators=2, order=4)
    record = nmp.fit(DATA, "iq", "theta_load", out=tmp_path / "py.toml", **args)
    code, _, err = cli("fit", "--data", str(DATA), "--input", "iq", "--output", "theta_load",
                       "--integrators", "2", "--order", "4", "--out", str(tmp_path / "cli.toml"))
    assert code == 0, err
    text = (tmp_path / "py.toml").read_text()
    assert text == (tmp_path / "cli.toml").read_text()
    p = nmp.plant(tmp_path / "py.toml")
    assert p.order == len(record["model"]["poles"])
    assert "[uncertainty]" in text
    # a str path, and the record is the one without out
    assert nmp.fit(DATA, "iq", "theta_load", out=str(tmp_path / "again.toml"), **args) == record
    assert sorted(os.listdir(tmp_path)) == ["again.toml", "cli.toml", "py.toml"]


@pytest.mark.parametrize("where", ["missing/m.toml", "a directory"])
def test_fit_out_to_a_bad_path_is_a_value_error_and_leaves_nothing(tmp_path, where):
    (tmp_path / "a directory").mkdir()
    out = tmp_path / where
    with pytest.raises(ValueError) as e:
        nmp.fit(DATA, "iq", "theta_load", integrators=2, order=4, out=out)
    assert f"cannot write '{out}'" in str(e.value), str(e.value)
    assert sorted(os.listdir(tmp_path)) == ["a directory"]
    assert os.listdir(tmp_path / "a directory") == []


def test_run_aways_are_refused_at_once_with_the_cli_s_words(cli):
    """Issue 36, items 1-3 from Python: the trial window goes through the sample budget before
    anything is allocated (``trial_start=-1e9`` killed the interpreter), a sampling period
    beyond the move is refused at once, and a noise that would overflow names its bound."""
    cases = [
        (
            lambda: nmp.learn("stage-case8", perturb="wn=3%", samples=2, trials=1, trial_start=-1e9),
            ("learn", "--plant", "stage-case8", "--perturb", "wn=3%", "--samples", "2",
             "--trials", "1", "--trial-start", "-1e9"),
            "budget",
        ),
        (
            lambda: nmp.simulate("stage-case8", "pptc", ts=1e50),
            ("simulate", "--plant", "stage-case8", "--method", "pptc", "--ts", "1e50"),
            "at most 0.05 s",
        ),
        (
            lambda: nmp.learn("stage-case8", perturb="wn=3%", samples=2, trials=1, noise=1e300),
            ("learn", "--plant", "stage-case8", "--perturb", "wn=3%", "--samples", "2",
             "--trials", "1", "--noise", "1e300"),
            "1e149",
        ),
    ]
    for call, args, needle in cases:
        start = time.monotonic()
        with pytest.raises(ValueError) as e:
            call()
        assert time.monotonic() - start < 5.0
        cli_msg = _cli_message(cli, *args)
        assert needle in str(e.value) and needle in cli_msg, (str(e.value), cli_msg)


def test_a_directory_as_plant_says_so(tmp_path):
    """Issue 36, item 7: a directory is not an unknown plant."""
    with pytest.raises(ValueError) as e:
        nmp.plant(str(tmp_path))
    assert "is a directory" in str(e.value)


def test_a_table_is_exported_as_it_is(cli, tmp_path):
    """Issue 36, item 5 from Python: ``export(ff=...)`` without a method exports the table
    (labelled ``table``); with a method beside it, it is refused in the CLI's words."""
    ff = tmp_path / "ff.csv"
    code, _, err = cli("design", "--plant", "stage-case8", "--method", "pptc", "--out", str(ff))
    assert code == 0, err
    r = nmp.export("stage-case8", ff=str(ff))
    assert r["design"]["method"] == "table"
    with pytest.raises(ValueError) as e:
        nmp.export("stage-case8", "pptc", ff=str(ff))
    assert "as it is" in str(e.value)


def _registered_studies():
    """The studies of `nmp::for_each_study!`, as `run_study` names them when refusing a name."""
    with pytest.raises(ValueError) as e:
        _nmp.run_study("no-such-study")
    msg = str(e.value)
    prefix = "no study 'no-such-study' (the studies: "
    assert msg.startswith(prefix) and msg.endswith(")"), msg
    return msg[len(prefix):-1].split(", ")


def test_run_study_refuses_a_name_that_is_no_study_naming_the_studies():
    names = _registered_studies()
    assert set(STUDIES) - {"design", "export"} <= set(names), names
    for name in ("", "design", "export", "Compare", "learn_from_trial"):
        with pytest.raises(ValueError, match=f"^no study '{name}' \\(the studies: "):
            _nmp.run_study(name)
    with pytest.raises(ValueError, match="^no study 'no-such-study' \\(the studies: design, "):
        _nmp.request_defaults("no-such-study")


@pytest.mark.parametrize("name", _registered_studies())
def test_every_registered_study_is_reachable(name):
    # its request's defaults, and run_study reaching that request: an unknown keyword is refused
    # with the keys of this study (before anything runs)
    keys = sorted(_nmp.request_defaults(name))
    with pytest.raises(TypeError) as e:
        _nmp.run_study(name, no_such_keyword=1)
    assert str(e.value) == (
        f"unexpected keyword argument 'no_such_keyword' (this study takes: {', '.join(keys)})"
    )
    # the native name and the package's function
    assert callable(getattr(_nmp, name)) and callable(getattr(nmp, name))
