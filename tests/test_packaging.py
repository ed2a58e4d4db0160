"""The installed package must contain every sub-package and its data."""

import tomllib
from pathlib import Path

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
