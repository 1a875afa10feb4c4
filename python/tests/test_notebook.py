"""The tutorial notebook (python/examples/tutorial.ipynb) runs: its code cells, in order, in one
namespace, with matplotlib's non-interactive backend, from python/examples. This is what
Jupyter would run, without Jupyter (which CI does not install: see docs/src/howto/python.md)."""

import json
import pathlib

import pytest

NOTEBOOK = pathlib.Path(__file__).resolve().parents[1] / "examples" / "tutorial.ipynb"


def test_tutorial_notebook_runs(monkeypatch: pytest.MonkeyPatch) -> None:
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    monkeypatch.chdir(NOTEBOOK.parent)
    cells = json.loads(NOTEBOOK.read_text(encoding="utf-8"))["cells"]
    code = [c for c in cells if c["cell_type"] == "code"]
    assert code, "the notebook has code cells"
    namespace: dict = {"__name__": "__main__"}
    for i, cell in enumerate(code):
        source = "".join(cell["source"])
        exec(compile(source, f"{NOTEBOOK.name}, code cell {i + 1}", "exec"), namespace)
    plt.close("all")
    # the steps reached their results
    assert namespace["runs"]["pptc"]["metrics"]["max_error_frames"] < 1e-12
    median = namespace["median"]
    assert median[-1] < median[0] * 1e-3, "learning lowered the error"
