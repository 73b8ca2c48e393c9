"""Where the package's data (config/, urdf/, models/) lives.

One place decides it, in this order:

1. ``HP_SHARE_DIR`` in the environment (an explicit override);
2. the ament index (a colcon install: ``install/humanoid_primitives/share/humanoid_primitives``);
3. the source tree (running from a checkout, or an editable install);
4. ``<sys.prefix>/share/humanoid_primitives`` (a plain ``pip install`` of the package).
"""

from __future__ import annotations

import hashlib
import io
import json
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


def array_sha256(array) -> str:
    """Hash of an array's bytes, recorded beside every array file this package writes."""
    import numpy as np

    return hashlib.sha256(np.ascontiguousarray(array).tobytes()).hexdigest()


def without_suffix(path: str | Path) -> Path:
    """``x.npz`` / ``x.json`` -> ``x``; other names are kept whole (``models/lb.v2``)."""
    path = Path(path)
    return path.with_suffix("") if path.suffix in (".npz", ".json") else path


def write_arrays(path: str | Path, arrays: dict, meta: dict) -> Path:
    """Write ``<path>.npz`` (compressed arrays) and ``<path>.json`` (``meta`` plus the sha256
    of every array), atomically. Returns the .npz path."""
    import numpy as np

    base = without_suffix(path)
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    document = dict(meta, sha256={name: array_sha256(a) for name, a in arrays.items()})
    npz, sidecar = base.parent / (base.name + ".npz"), base.parent / (base.name + ".json")
    write_atomically(npz, buffer.getvalue())
    write_atomically(sidecar, (json.dumps(document, indent=2) + "\n").encode())
    return npz


def read_arrays(path: str | Path, names) -> tuple[dict, dict]:
    """Read what :func:`write_arrays` wrote, with ``allow_pickle=False``; ValueError when a
    file cannot be read or an array does not match its recorded sha256."""
    import numpy as np

    base = without_suffix(path)
    npz, sidecar = base.parent / (base.name + ".npz"), base.parent / (base.name + ".json")
    try:
        meta = json.loads(sidecar.read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise ValueError(f"{sidecar}: cannot read the metadata ({error})") from None
    try:
        with np.load(npz, allow_pickle=False) as data:
            arrays = {name: np.array(data[name]) for name in names}
    except (OSError, ValueError, KeyError) as error:
        raise ValueError(f"{npz}: cannot read the arrays ({error})") from None
    for name, array in arrays.items():
        if array_sha256(array) != meta.get("sha256", {}).get(name):
            raise ValueError(f"{npz}: array {name} does not match its sha256 in {sidecar} (corrupted or edited)")
    return arrays, meta


def source_dir() -> Path | None:
    """The checkout this package runs from, if it does (generators write there)."""
    return _SOURCE_ROOT if (_SOURCE_ROOT / "setup.py").is_file() and _looks_like_share(_SOURCE_ROOT) else None
