"""Exceptions: the library's messages, the infeasible class, internal failures, and no panic
reaching the interpreter."""

import threading
import time
import _thread

import pytest

import nmp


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
