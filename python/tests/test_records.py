"""The TypedDicts of ``nmp.records`` name exactly the keys the library's records have."""

import typing

import nmp
from nmp import records as R


def keys(td):
    return set(typing.get_type_hints(td)) | set(td.__annotations__)


def check(record, td, where):
    required = getattr(td, "__required_keys__", set())
    assert required <= set(record), f"{where}: missing {sorted(required - set(record))}"
    assert set(record) <= keys(td), f"{where}: keys not in {td.__name__}: {sorted(set(record) - keys(td))}"


def test_compare_and_simulate_records():
    c = nmp.compare(methods=["zpetc", "pptc"])
    check(c, R.CompareReport, "compare")
    for m in c["methods"]:
        check(m, R.MethodRecord, "compare.methods[]")
    check(c["feedback"], R.FeedbackSections, "compare.feedback")
    check(c["table_2_2_ordering"], R.Ordering, "compare.table_2_2_ordering")
    s = nmp.simulate("stage-case8", "pptc")["metrics"]
    check(s, R.SimulateMetrics, "simulate.metrics")
    check(s["feedback"], R.FeedbackSummary, "simulate.metrics.feedback")


def test_advise_sweep_and_robust_records():
    a = nmp.advise("stage-case8")
    check(a, R.AdviseReport, "advise")
    for c in a["candidates"]:
        check(c, R.AdviseCandidate, "advise.candidates[]")
    w = nmp.sweep(preactuation=(0.5, 6, 3))
    check(w, R.SweepReport, "sweep")
    for m in w["methods"]:
        check(m, R.SweepMethod, "sweep.methods[]")
        if "fit" in m:
            check(m["fit"], R.SweepFit, "sweep.methods[].fit")
    r = nmp.robust(perturb="wn=3%", samples=4, methods=["pptc", "zpetc"],
                   sweep="pole2.wn:-5%:5%:3")
    check(r, R.RobustReport, "robust")
    check(r["perturb"], R.Perturbation, "robust.perturb")
    for m in r["methods"]:
        check(m, R.MethodRobustness, "robust.methods[]")
    check(r["sweep"], R.Sensitivity, "robust.sweep")
    for c in r["sweep"]["curves"]:
        check(c, R.SensitivityCurve, "robust.sweep.curves[]")


def test_the_other_studies_records():
    data = "crates/nmp-cli/tests/data/multisine_a_4periods.csv"
    import pathlib

    data = str(pathlib.Path(__file__).resolve().parents[2] / data)
    check(nmp.mrff(), R.MrffReport, "mrff")
    check(nmp.tables(), R.TablesReport, "tables")
    check(nmp.cases(), R.CasesReport, "cases")
    check(nmp.wave(), R.WaveReport, "wave")
    check(nmp.pneumatic(), R.PneumaticReport, "pneumatic")
    check(nmp.frf(data=data, input="iq", output="theta_load"), R.FrfReport, "frf")
    f = nmp.fit(data=data, input="iq", output="theta_load", band=(0.5, 1000.0))
    check(f, R.FitReport, "fit")
    assert f["band"] == {"from_hz": 0.5, "to_hz": 1000.0}
    assert all(r["in_band"] for r in f["model"]["roots"])
    assert f["fit"]["holdout_median_relative_error"] > 0


def test_the_learn_record():
    r = nmp.learn("stage-case8", perturb="wn=3%", samples=3, trials=2)
    check(r, R.LearnReport, "learn")
    for t in r["trials"]:
        check(t, R.LearnTrial, "learn.trials[]")
    assert r["trials"][2]["median_max_error"] < 1e-2 * r["trials"][0]["median_max_error"]


def test_learning_from_a_measured_trial(tmp_path):
    """The machine path from Python: the next feedforward from the CSVs of ``design --out``
    and a trial (here ``simulate``'s trace on another plant), as the CLI's ``learn --ff
    --trial`` gives it."""
    import numpy as np

    ff = nmp.design("stage-case8", "pptc")
    (tmp_path / "ff.csv").write_text(
        "t,u,y_nominal\n"
        + "".join(f"{float(t)!r},{float(u)!r},{float(y)!r}\n" for t, u, y in zip(ff["t"], ff["u"], ff["y_nominal"]))
    )
    tr = nmp.simulate("stage-case8", "pptc", true_plant="stage-case6")["trace"]
    (tmp_path / "trial.csv").write_text(
        "t,error\n" + "".join(f"{float(t)!r},{float(e)!r}\n" for t, e in zip(tr["t"], tr["error"]))
    )
    nxt = nmp.learn_from_trial(tmp_path / "ff.csv", tmp_path / "trial.csv", plant="stage-case8")
    assert len(nxt["t"]) == len(nxt["u"]) == len(nxt["y_nominal"]) == len(tr["t"])
    r = nxt["report"]
    assert r["law"] == "norm-optimal"
    assert r["predicted_max_error"] < r["measured_max_error"]
    assert np.max(np.abs(nxt["u"] - np.interp(nxt["t"], ff["t"], ff["u"]))) > 0.0
