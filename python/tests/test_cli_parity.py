"""The studies from Python give the records of the CLI's --json on the same inputs."""

import pytest

import nmp
from conftest import ROOT, assert_same


def test_compare_defaults_equal_the_cli(cli_json):
    assert_same(nmp.compare(), cli_json("compare"))


def test_compare_on_a_subset_of_methods_equals_the_cli(cli_json):
    ours = nmp.compare("stage-case6", methods=["zpetc", "cpmi", "pptc"])
    assert_same(
        ours, cli_json("compare", "--plant", "stage-case6", "--methods", "zpetc,cpmi,pptc")
    )
    assert [m["method"] for m in ours["methods"]] == ["zpetc", "cpmi", "pptc"]


def test_advise_equals_the_cli(cli_json):
    assert_same(nmp.advise("stage-case8"), cli_json("advise", "--plant", "stage-case8"))
    assert_same(
        nmp.advise("stage-case8", preactuation_budget=0.02, umax=120),
        cli_json(
            "advise", "--plant", "stage-case8", "--preactuation-budget", "0.02", "--umax", "120"
        ),
    )


def test_sweep_equals_the_cli(cli_json):
    ours = nmp.sweep(preactuation=(0.5, 6, 4))
    assert_same(ours, cli_json("sweep", "--preactuation", "0.5:6:4"))
    assert "fit" in ours["methods"][0]


def test_robust_equals_the_cli(cli_json):
    # a short study with a sensor and a sweep: the same draws from the same seed
    ours = nmp.robust(perturb="wn=3%,gain=2%", samples=24, seed=7, methods=["zpetc", "pptc"],
                      quantization=1e-9, noise=2e-9, sweep="pole2.wn:-5%:5%:3")
    assert_same(
        ours,
        cli_json("robust", "--perturb", "wn=3%,gain=2%", "--samples", "24", "--seed", "7",
                 "--methods", "zpetc,pptc", "--quantization", "1e-9", "--noise", "2e-9",
                 "--sweep", "pole2.wn:-5%:5%:3"),
    )
    assert [m["method"] for m in ours["methods"]] == ["zpetc", "pptc"]
    assert ours["samples"] == 24 and ours["seed"] == 7
    with pytest.raises(ValueError, match="perturb"):
        nmp.robust(perturb="wn=lots")


def test_mrff_equals_the_cli(cli_json):
    assert_same(nmp.mrff(), cli_json("mrff"))
    assert_same(nmp.mrff("stage-case8"), cli_json("mrff", "--plant", "stage-case8"))


def test_wave_equals_the_cli(cli_json):
    assert_same(
        nmp.wave(length=1.2, position=0.12, points=20, traces=True),
        cli_json(
            "wave", "--length", "1.2", "--position", "0.12", "--points", "20", "--traces"
        ),
    )


def test_pneumatic_equals_the_cli(cli_json):
    # one run (the study takes seconds): a delay other than the default
    assert_same(nmp.pneumatic(delay=0.008), cli_json("pneumatic", "--delay", "0.008"))


@pytest.mark.parametrize(
    "args,kwargs",
    [
        (["--plant", "stage-case8", "--method", "pptc"], dict(plant="stage-case8", method="pptc")),
        (
            ["--plant", "gantry:lm=0.3", "--method", "zpetc", "--no-feedback"],
            dict(plant="gantry:lm=0.3", method="zpetc", feedback=False),
        ),
        (
            ["--plant", "stage-case6", "--method", "fpptc", "--preactuation", "0.02"],
            dict(plant="stage-case6", method="fpptc", preactuation=0.02),
        ),
    ],
)
def test_simulate_metrics_equal_the_cli(cli_json, args, kwargs):
    assert_same(nmp.simulate(**kwargs)["metrics"], cli_json("simulate", *args))


def test_a_controller_dict_equals_the_same_controller_file(cli_json, tmp_path):
    pid = {"pid": {"kp": 5000.0, "ki": 10000.0, "kd": 30.0, "tau_d": 1e-3}}
    f = tmp_path / "pid.toml"
    f.write_text("[pid]\nkp = 5000.0\nki = 10000.0\nkd = 30.0\ntau_d = 1e-3\n")
    cli = cli_json("simulate", "--plant", "stage-case8", "--method", "zpetc", "--controller", str(f))
    from_dict = nmp.simulate("stage-case8", "zpetc", controller=pid)["metrics"]
    from_file = nmp.simulate("stage-case8", "zpetc", controller=f)["metrics"]
    assert from_dict["feedback"]["source"] != "automatic"
    for ours in (from_dict, from_file):
        for k in ("max_error_samples", "max_abs_feedback"):
            assert_same(ours[k], cli[k])
        assert_same(ours["feedback"]["phase_margin_deg"], cli["feedback"]["phase_margin_deg"])


def test_tables_and_cases_equal_the_cli(cli_json):
    assert_same(nmp.tables(), cli_json("tables"))
    assert_same(nmp.cases(ts=1e-3), cli_json("cases", "--ts", "1e-3"))


def test_frf_and_fit_equal_the_cli(cli_json):
    import pathlib

    data = pathlib.Path(ROOT) / "crates/nmp-cli/tests/data/multisine_a_4periods.csv"
    cols = ("--data", str(data), "--input", "iq", "--output", "theta_load")
    assert_same(nmp.frf(data, "iq", "theta_load"), cli_json("frf", *cols))
    assert_same(
        nmp.fit(data=data, input="iq", output="theta_load", integrators=2, order=4),
        cli_json("fit", *cols, "--integrators", "2", "--order", "4"),
    )
    with pytest.raises(ValueError, match="^order must be a number of poles"):
        nmp.fit(data=data, input="iq", output="theta_load", order="many")
