"""Fixtures: the CLI binary the Python results are checked against, and a relative comparison
of nested records."""

import json
import math
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


def cli_path(env=os.environ):
    """The `nmp` binary the tests run: NMP_BIN, else `release/nmp` in cargo's target directory
    (CARGO_TARGET_DIR, relative to the repository root where cargo is run, else `target`)."""
    if env.get("NMP_BIN"):
        return pathlib.Path(env["NMP_BIN"])
    target = ROOT / env.get("CARGO_TARGET_DIR", "target")
    return target / "release" / ("nmp.exe" if os.name == "nt" else "nmp")


@pytest.fixture(scope="session")
def cli():
    """Runs the `nmp` binary (`cli_path()`, built if missing) and returns (exit code, stdout,
    stderr)."""
    path = str(cli_path())
    if not os.path.exists(path):
        subprocess.run(
            ["cargo", "build", "--release", "-p", "nmp-cli"], cwd=ROOT, check=True
        )

    def run(*args):
        p = subprocess.run([path, *args], capture_output=True, text=True, cwd=ROOT)
        return p.returncode, p.stdout, p.stderr

    return run


@pytest.fixture(scope="session")
def cli_json(cli):
    """The parsed `--json` output of a CLI command (which must succeed)."""

    def run(*args):
        code, out, err = cli(*args, "--json")
        assert code == 0, err
        return json.loads(out)

    return run


def assert_same(a, b, rel=1e-12, path="$"):
    """Asserts that two records have the same keys, lists of the same lengths, equal strings
    and numbers within `rel` (relative; absolute near zero)."""
    if isinstance(b, dict):
        assert isinstance(a, dict), f"{path}: {type(a).__name__} is not a dict"
        assert set(a) == set(b), f"{path}: keys {sorted(set(a) ^ set(b))} differ"
        for k in b:
            assert_same(a[k], b[k], rel, f"{path}.{k}")
    elif isinstance(b, list):
        assert isinstance(a, (list, tuple)), f"{path}: {type(a).__name__} is not a list"
        assert len(a) == len(b), f"{path}: length {len(a)} against {len(b)}"
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, rel, f"{path}[{i}]")
    elif isinstance(b, bool) or b is None or isinstance(b, str):
        assert a == b, f"{path}: {a!r} against {b!r}"
    elif isinstance(b, (int, float)):
        assert isinstance(a, (int, float)) and not isinstance(a, bool), f"{path}: {a!r}"
        assert math.isclose(a, b, rel_tol=rel, abs_tol=rel * 1e-300), (
            f"{path}: {a!r} against {b!r}"
        )
    else:
        raise AssertionError(f"{path}: unexpected {type(b).__name__}")
