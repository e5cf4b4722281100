"""What a worker's results depend on: Python, package versions and a hash of the code.

The cluster's check (``spm_control.tools.cluster``) compares every worker's
:func:`environment` with the client's before any run, and each task checks its worker again
(:func:`check_environment`, in the tasks of ``spm_sim.study`` and ``spm_sim.tune``).  Both
sides import this module: it is in ``spm_sim`` because a worker runs spm_sim's code, spm_sim
may not import the tools and spm_control may not import spm_sim (docs/architecture.md), and
the hash covers both packages.
"""
from __future__ import annotations

import functools
import hashlib
import sys
from importlib import metadata
from pathlib import Path

#: packages whose versions must be the same wherever a study runs (besides dask's own)
CHECKED_PACKAGES = ('spm_control', 'numpy', 'numba', 'llvmlite', 'scipy')


def package_version() -> str | None:
    """Version of the installed spm_control distribution (None when it is not installed)."""
    try:
        return metadata.version('spm_control')
    except metadata.PackageNotFoundError:
        return None


@functools.lru_cache(maxsize=None)
def environment() -> dict:
    """Return what a result may depend on here: Python, package versions, the code.

    ``code``: SHA-256 of the source files of spm_control and spm_sim (relative path and
    bytes, sorted), so two installs of one version with different code differ too.
    """
    import spm_control
    import spm_sim
    versions = {}
    for name in CHECKED_PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    h = hashlib.sha256()
    for pkg in (spm_control, spm_sim):
        root = Path(pkg.__file__).resolve().parent
        for f in sorted(root.rglob('*.py')):
            h.update(f'{pkg.__name__}/{f.relative_to(root).as_posix()}\n'.encode())
            h.update(f.read_bytes())
    return {'python': '.'.join(map(str, sys.version_info[:3])), 'packages': versions,
            'code': h.hexdigest()}


class EnvironmentMismatch(RuntimeError):
    """A worker's Python, packages or code differ from the client's."""


def environment_differences(mine: dict, theirs: dict) -> list[str]:
    """Return 'what: theirs != mine' for every item of ``theirs`` that differs from ``mine``."""
    out = []
    if theirs.get('python') != mine.get('python'):
        out.append(f'python {theirs.get("python")} (client: {mine.get("python")})')
    for name, v in mine.get('packages', {}).items():
        w = theirs.get('packages', {}).get(name)
        if w != v:
            out.append(f'{name} {w or "missing"} (client: {v or "missing"})')
    if theirs.get('code') != mine.get('code'):
        out.append(f'code sha256 {str(theirs.get("code"))[:12]} (client: '
                   f'{str(mine.get("code"))[:12]}): another version of spm_control/spm_sim')
    return out


def check_environment(expect: dict | None) -> None:
    """Raise EnvironmentMismatch when this process differs from ``expect`` (environment())."""
    if expect is not None:
        diff = environment_differences(expect, environment())
        if diff:
            raise EnvironmentMismatch('this worker differs from the client: ' + '; '.join(diff))
