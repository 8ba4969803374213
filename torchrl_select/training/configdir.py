"""Where this install's Hydra configs are: the one place that decides.

The configs live in the repository's top-level ``conf/`` and ship inside the wheel as the
package ``torchrl_select.conf`` (``pyproject.toml`` maps it to ``conf/``). So an installed
package (``pip install <wheel>``) finds them beside its modules, and a clone (an editable
install, or ``PYTHONPATH`` pointing at it) finds them beside the package directory. The
entry point (:mod:`~torchrl_select.training.app`), the command-line check, the resume
allow-list (:mod:`~torchrl_select.training.targets`) and the tests all read
:data:`CONF_DIR`. Another Hydra app can put these configs on its search path with
``hydra.searchpath=[pkg://torchrl_select.conf]`` where the package is installed.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["CONF_DIR", "PRIMARY_CONFIGS", "find_conf_dir"]

#: The primary configs of the entry point (``--config-name``): DDPG, TD3, SAC.
PRIMARY_CONFIGS = ("config", "td3", "sac")
_PACKAGE = Path(__file__).resolve().parents[1]  # torchrl_select/


def find_conf_dir(package: Path = _PACKAGE) -> Path:
    """The config directory of the ``torchrl_select`` package at ``package``.

    Args:
        package: the directory of the ``torchrl_select`` package. Defaults to this one.

    Returns:
        ``<package>/conf`` (an installed wheel), else ``<package>/../conf`` (a clone).

    Raises:
        FileNotFoundError: neither holds ``config.yaml``.

    Examples:
        >>> (find_conf_dir() / "config.yaml").is_file()
        True
    """
    candidates = (package / "conf", package.parent / "conf")
    for candidate in candidates:
        if (candidate / "config.yaml").is_file():
            return candidate
    where = " or ".join(str(c) for c in candidates)
    raise FileNotFoundError(
        f"torchrl_select's configs are missing: no config.yaml in {where}. Install the package "
        "from its wheel or from a clone of the repository (README.md, section Install)."
    )


CONF_DIR: Path = find_conf_dir()  #: this install's config directory
