"""The wheel, installed without a clone: it ships its configs, and its console scripts train
and analyse from an empty directory.

The wheel is built from a copy of this checkout (``pip wheel --no-deps --no-build-isolation``)
and installed non-editable into a fresh virtual environment whose dependencies are this
environment's (a ``.pth`` file naming its site-packages directories). The repository itself
is never on that environment's path, so what runs is the installed package.
"""

from __future__ import annotations

import importlib.metadata
import json
import os
import shutil
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest
from _tiny import ROOT, TINY_PENDULUM

SOURCES = ("pyproject.toml", "README.md", "torchrl_select", "conf")

# Which package runs, where its configs are, and Hydra's pkg:// path to them (another app's way).
PROBE = """
import torchrl_select.training.config as c
from hydra import compose, initialize_config_module
print(c.__file__, c.CONF_DIR)
with initialize_config_module("torchrl_select.conf", version_base="1.3"):
    print(compose("td3").algo._target_)
"""


def _site_dirs() -> list[str]:
    """This environment's site-packages directories (never the repository)."""
    dirs = [p for p in sys.path if Path(p).name in ("site-packages", "dist-packages")]
    return [p for p in dict.fromkeys(dirs) if Path(p).is_dir()]


def _run(cmd: list[str], cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "HYDRA_FULL_ERROR")}
    env.update(OMP_NUM_THREADS="1", PYTHONNOUSERSITE="1")
    out = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert out.returncode == 0, f"{cmd}\n{out.stdout[-2000:]}\n{out.stderr[-3000:]}"
    return out


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """The wheel of this checkout, built from a copy of its sources."""
    tmp = tmp_path_factory.mktemp("wheel")
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info", "build")
    for name in SOURCES:
        source, target = ROOT / name, tmp / "src" / name
        if source.is_dir():
            shutil.copytree(source, target, ignore=ignore)
        else:
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, target)
    pip = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--no-index"]
    _run([*pip, "--wheel-dir", str(tmp / "dist"), str(tmp / "src")], cwd=tmp)
    (found,) = (tmp / "dist").glob("torchrl_select-*.whl")
    return found


@pytest.fixture(scope="module")
def installed(wheel, tmp_path_factory) -> Path:
    """``bin/`` of a fresh virtual environment with the wheel installed (not editable)."""
    env_dir = tmp_path_factory.mktemp("venv")
    venv.create(env_dir, with_pip=False, symlinks=os.name != "nt")
    bin_dir = env_dir / ("Scripts" if os.name == "nt" else "bin")
    python = str(bin_dir / "python")
    out = _run([python, "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"], env_dir)
    site = Path(out.stdout.strip())
    (site / "_torchrl_select_test_deps.pth").write_text("\n".join(_site_dirs()) + "\n")
    # this environment's pip, run by the new interpreter: it installs into the new environment
    pip = [python, "-m", "pip", "install", "--no-deps", "--no-index", "--ignore-installed"]
    _run([*pip, str(wheel)], cwd=env_dir)
    return bin_dir


def test_the_wheel_holds_every_module_and_config(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    sources = (ROOT / "torchrl_select").rglob("*")  # modules and package data (templates)
    modules = {p.relative_to(ROOT).as_posix() for p in sources if p.suffix in (".py", ".md")}
    configs = {
        "torchrl_select/conf/" + p.relative_to(ROOT / "conf").as_posix()
        for p in (ROOT / "conf").rglob("*.yaml")
    }
    assert "torchrl_select/conf/td3.yaml" in configs
    assert "torchrl_select/analysis/summary_template.md" in modules
    assert sorted(modules - names) == [] and sorted(configs - names) == []


@pytest.mark.slow
def test_installed_console_scripts_train_and_analyse_from_an_empty_directory(installed, tmp_path):
    site = installed.parent
    module, conf_dir, pkg_algo = _run(
        [str(installed / "python"), "-c", PROBE], tmp_path
    ).stdout.split()
    print(module, conf_dir, pkg_algo)
    assert Path(module).is_relative_to(site) and not Path(module).is_relative_to(ROOT)
    assert Path(conf_dir) == Path(module).parent.parent / "conf"  # inside the installed package
    assert pkg_algo == "torchrl_select.training.parts.td3"

    work = tmp_path / "empty"
    work.mkdir()
    train = [str(installed / "torchrl-select-train"), "--config-name", "td3", "sampler=topk2"]
    out = _run([*train, *TINY_PENDULUM], work)
    print(out.stdout[-1000:], out.stderr[-1000:])
    (finished,) = (work / "outputs").glob("*/*/finished.json")
    run_dir = finished.parent
    assert json.loads(finished.read_text())["frames"] == 400
    assert (run_dir / "td3_pendulum.log").stat().st_size > 0  # <algo>_<env>.log, not empty
    config = (run_dir / ".hydra" / "config.yaml").read_text()
    assert "_target_: torchrl_select.training.parts.td3" in config
    hydra_yaml = (run_dir / ".hydra" / "hydra.yaml").read_text()
    assert f"path: {conf_dir}\n" in hydra_yaml  # Hydra read the installed configs
    software = json.loads((run_dir / "run.json").read_text())["software"]
    assert software["code"] is None  # no checkout, so no commit: the version names the code
    assert software["packages"]["torchrl_select"] == importlib.metadata.version("torchrl_select")

    analysis = [str(installed / "torchrl-select-analysis"), "sweep", "outputs"]
    out = _run([*analysis, "--reps", "200", "--curve-reps", "100"], work)
    print(out.stdout)
    assert "1 runs in 1 group(s), 0 skipped" in out.stdout
    assert (work / "outputs" / "analysis" / "summary.md").is_file()
