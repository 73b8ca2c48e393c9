"""Where the package's data (config/, urdf/, models/) lives.

One place decides it, in this order:

1. ``HP_SHARE_DIR`` in the environment (an explicit override);
2. the ament index (a colcon install: ``install/humanoid_primitives/share/humanoid_primitives``);
3. the source tree (running from a checkout, or an editable install);
4. ``<sys.prefix>/share/humanoid_primitives`` (a plain ``pip install`` of the package).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

PACKAGE_NAME = "humanoid_primitives"
_SOURCE_ROOT = Path(__file__).resolve().parent.parent


def _looks_like_share(path: Path) -> bool:
    return (path / "urdf" / "humanoid.urdf").is_file() and (path / "config").is_dir()


def share_dir() -> Path:
    """The directory holding ``config/``, ``urdf/`` and ``models/``."""
    override = os.environ.get("HP_SHARE_DIR")
    if override:
        path = Path(override)
        if not _looks_like_share(path):
            raise FileNotFoundError(f"HP_SHARE_DIR={override} has no urdf/humanoid.urdf and config/")
        return path
    candidates = []
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

        try:
            candidates.append(Path(get_package_share_directory(PACKAGE_NAME)))
        except (PackageNotFoundError, OSError):  # OSError: AMENT_PREFIX_PATH unset
            pass
    except ImportError:  # pragma: no cover - ament_index_python ships with rclpy
        pass
    candidates += [_SOURCE_ROOT, Path(sys.prefix) / "share" / PACKAGE_NAME]
    for path in candidates:
        if _looks_like_share(path):
            return path
    searched = ", ".join(str(p) for p in candidates)
    raise FileNotFoundError(f"cannot find the {PACKAGE_NAME} share directory (searched {searched})")


def urdf_path() -> Path:
    """The humanoid URDF shipped with the package."""
    return share_dir() / "urdf" / "humanoid.urdf"


def config_path(name: str) -> Path:
    """A file in ``config/``, e.g. ``config_path("simulator.yaml")``."""
    return share_dir() / "config" / name


def write_atomically(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and ``os.replace``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        tmp.write_bytes(data)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
