"""The wheel: it holds every module and model, and runs Case 3 when installed outside
the source tree (``pip wheel . --no-deps``, then a fresh venv)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(ROOT), "--no-deps", "-q",
                    "-w", str(out)], check=True, cwd=out, timeout=600)
    (built,) = out.glob("fwmr_drake-*.whl")
    return built


@pytest.mark.slow
def test_the_wheel_holds_every_module_and_model(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    modules = {path.relative_to(ROOT).as_posix()
               for path in (ROOT / "fwmr_drake").rglob("*.py")}
    models = {f"fwmr_drake/models/{path.name}" for path in (ROOT / "models").iterdir()
              if path.suffix in (".sdf", ".xml")}
    assert "fwmr_drake/models/package.xml" in models
    assert modules | models <= names, sorted((modules | models) - names)


@pytest.mark.slow
def test_an_installed_wheel_runs_case3_outside_the_source_tree(wheel, tmp_path):
    """A fresh venv with the wheel installed into it, run from a folder outside the tree.

    For speed, the venv borrows this interpreter's installed dependencies (Drake among
    them) through a path entry in a ``.pth`` file. A path entry adds the folder to
    ``sys.path`` after the venv's own site-packages and runs none of the ``.pth`` files
    in it, so the editable install of the source tree stays out of the venv.
    """
    env = {key: value for key, value in os.environ.items() if key != "PYTHONPATH"}
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, env=env,
                   timeout=300)
    python = venv / "bin" / "python"
    subprocess.run([str(python), "-m", "pip", "install", "-q", "--no-deps", "--no-index",
                    str(wheel)], check=True, cwd=tmp_path, env=env, timeout=300)
    site = subprocess.run([str(python), "-c", "import sysconfig; "
                           "print(sysconfig.get_paths()['purelib'])"], cwd=tmp_path,
                          env=env, capture_output=True, text=True, check=True).stdout.strip()
    borrowed = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    (Path(site) / "borrowed_dependencies.pth").write_text("\n".join(sorted(borrowed)) + "\n")
    where = subprocess.run(
        [str(python), "-c", "import fwmr_drake.drake.multibody.models as models; "
         "print(models.__file__); print(models.MODELS_PACKAGE_XML)"],
        capture_output=True, text=True, check=True, cwd=tmp_path, env=env, timeout=300)
    module, package_xml = where.stdout.split()
    assert Path(module).is_relative_to(venv)           # the wheel's copy, not the tree's
    assert Path(package_xml).is_relative_to(venv) and Path(package_xml).is_file()
    run = subprocess.run([str(python), "-m", "fwmr_drake", "case3", "--duration", "2",
                          "--out", str(tmp_path / "case3")],
                         capture_output=True, text=True, cwd=tmp_path, env=env, timeout=600)
    assert run.returncode == 0, run.stderr
    assert json.loads((tmp_path / "case3" / "metrics.json").read_text())["case"] == "case3"
    times = np.loadtxt(tmp_path / "case3" / "timeseries.csv", delimiter=",", skiprows=1,
                       usecols=0)
    assert times[-1] == pytest.approx(2.0)
    assert (tmp_path / "case3" / "animation.html").stat().st_size > 1_000_000
