"""Fixtures for the Python binding tests. CTest sets the environment (tests/CMakeLists.txt):
PYTHONPATH=build/python, TUMBLE_CLI (the tumble executable), TUMBLE_GEN_SCENE (the random scene
generator), TUMBLE_SCENES (the shipped scenes)."""
import csv
import json
import os
import subprocess

import pytest


def _env(name):
    value = os.environ.get(name)
    if not value:
        pytest.fail(f"{name} is not set: run these tests through ctest (tests/CMakeLists.txt)")
    return value


@pytest.fixture(scope="session")
def cli():
    return _env("TUMBLE_CLI")


@pytest.fixture(scope="session")
def scenes():
    return _env("TUMBLE_SCENES")


@pytest.fixture(scope="session")
def random_scene(tmp_path_factory):
    """Writes a generated scene (tools/scenegen) and returns its path."""
    generator = _env("TUMBLE_GEN_SCENE")
    directory = tmp_path_factory.mktemp("generated")

    def make(kind, *arguments):
        path = directory / ("_".join([kind, *arguments]).replace("-", "") + ".json")
        text = subprocess.run([generator, kind, *arguments], check=True, capture_output=True,
                              text=True).stdout
        path.write_text(text)
        return str(path)

    return make


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def run_cli(cli, scene, directory, *arguments):
    return subprocess.run([cli, "run", scene, "-o", str(directory), *arguments],
                          capture_output=True, text=True)


def load_json(path):
    with open(path) as f:
        return json.load(f)
