"""Shared pytest setup: the source-tree package on sys.path and the shared test models."""
import os
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "python"))
DATA = Path(os.environ.get("MESHCOLORS_DATA", REPO / "tests" / "data"))  # public-domain models in the repo


def _model(folder, obj, texture):
    path = DATA / folder / obj
    if not path.exists():
        raise FileNotFoundError(f"test model {path} is missing (tests/data is part of the repository)")
    import meshcolors as mc
    d = mc.load_obj(str(path))
    mesh = mc.Mesh(d["positions"], d["face_sizes"], d["corner_vertices"], d["corner_uvs"])
    return mesh, mc.Image.read(str(DATA / folder / texture))


@pytest.fixture(scope="session")
def spot():
    return _model("spot", "spot_triangulated.obj", "spot_texture.png")


@pytest.fixture(scope="session")
def blub():
    return _model("blub", "blub_triangulated.obj", "blub_texture.png")


@pytest.fixture(scope="session")
def blub_quads():
    return _model("blub", "blub_quadrangulated.obj", "blub_texture.png")
