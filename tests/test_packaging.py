"""The installed package must contain every sub-package and its data."""

import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_every_subpackage_is_listed_in_pyproject():
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    on_disk = {
        ".".join(p.parent.relative_to(ROOT).parts)
        for p in (ROOT / "dynmodel").rglob("__init__.py")
        if "data" not in p.parent.relative_to(ROOT / "dynmodel").parts or p.parent.name == "data"
    }
    assert on_disk - listed == set(), f"add these to [tool.setuptools] packages: {sorted(on_disk - listed)}"


def test_schemas_are_installed():
    from dynmodel import schema

    assert {"landmarks", "trajectories", "aligned", "manipulated"} <= set(schema.kinds())


def test_bundled_data_is_complete():
    from dynmodel import data
    import hashlib

    sums = (data.data_dir() / "SHA256SUMS").read_text().split("\n")
    for line in filter(None, sums):
        digest, name = line.split()
        assert hashlib.sha256((data.data_dir() / name).read_bytes()).hexdigest() == digest, name
    assert len(data.grid_clip_names()) == 11


# -- building a wheel: quiet with both ends of the build backend's tested range ---------------

def _build_wheel(tmp_path, setuptools_pin):
    """Build a wheel of a clean copy of the checkout (no stale build/ folder) with pip, as
    ``pip install .`` would, and return pip's verbose log (which includes setuptools' output)."""
    import os
    import shutil
    import subprocess
    import sys

    src = tmp_path / "src"
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(".git", "build", "*.egg-info", "__pycache__",
                                                             ".ci", "reports", ".pytest_cache", ".hypothesis"))
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONDONTWRITEBYTECODE", "PIP_CONSTRAINT")}
    if setuptools_pin:
        (tmp_path / "constraints.txt").write_text(setuptools_pin + "\n")
        env["PIP_CONSTRAINT"] = str(tmp_path / "constraints.txt")  # applies to the isolated build env
    run = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-v", "-w", str(tmp_path / "wheel"),
                          str(src)], capture_output=True, text=True, env=env, timeout=600)
    log = run.stdout + run.stderr
    if run.returncode != 0 and ("No matching distribution" in log or "NewConnectionError" in log
                                or "Temporary failure in name resolution" in log):
        pytest.skip(f"no package index to fetch {setuptools_pin or 'setuptools'} from")
    assert run.returncode == 0, log[-3000:]
    return log


@pytest.mark.slow
@pytest.mark.parametrize("setuptools_pin", ["setuptools==77.0.3", None], ids=["lowest", "newest"])
def test_wheel_builds_without_warnings(tmp_path, setuptools_pin):
    import re
    import zipfile

    log = _build_wheel(tmp_path, setuptools_pin)
    noisy = [line.strip() for line in log.splitlines()
             if re.search(r"\bwarn(ing)?s?\b|\w*Warning\b|deprecat|absent from the .packages.", line, re.IGNORECASE)]
    assert noisy == [], "the build warns:\n" + "\n".join(noisy[:20])
    (wheel,) = (tmp_path / "wheel").glob("dynmodel-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    assert {"dynmodel/_schemas/dynamics_model.toml", "dynmodel/report/templates/report.html.j2",
            "dynmodel/data/SHA256SUMS", "dynmodel/data/grid/landmarks/grid_dlib68.npz",
            "dynmodel/experiment/static/index.html", "dynmodel/experiment/vendor/jspsych.min.js"} <= names
    meta = next(n for n in names if n.endswith(".dist-info/METADATA"))
    metadata = zipfile.ZipFile(wheel).read(meta).decode()
    assert "License-Expression: BSD-3-Clause" in metadata
    assert "License-File: LICENSE" in metadata
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names), "LICENSE is not in the wheel"


def test_every_data_folder_is_installed():
    """A folder of data files under dynmodel/ that pyproject does not declare is left out of the
    wheel (the demo then fails on a fresh install: it happened to the word boundaries)."""
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed, data = set(cfg["packages"]), cfg.get("package-data", {})
    missing = []
    for folder in sorted(p for p in (ROOT / "dynmodel").rglob("*") if p.is_dir() and p.name != "__pycache__"):
        files = [f for f in folder.iterdir() if f.is_file() and f.suffix not in (".py", ".pyc")]
        if not files:
            continue
        name = ".".join(folder.relative_to(ROOT).parts)
        if name not in listed or name not in data and not (folder / "__init__.py").exists():
            missing.append(name)
    assert missing == [], f"declare these data folders in pyproject's packages and package-data: {missing}"
