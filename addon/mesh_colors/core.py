"""The meshcolors package, imported once like any other package.

``mc`` is the package: the installed wheel (the Blender 4.2+ extension installs it into
Blender's extension site-packages; a source checkout puts python/ on sys.path), else the copy
vendored inside this add-on (the legacy zip for Blender 3.x-4.1, scripts/build_addon.py).
When neither imports, ``mc`` is None and ``ERROR`` is one readable sentence that the panel shows
in red and the operators report: the add-on still registers. ``MESHCOLORS_ADDON_NO_VENDORED=1``
ignores a vendored copy (tests, or a newer core on PYTHONPATH).
"""
import os
import platform
import re
import sys

_HERE = os.path.dirname(os.path.abspath(__file__))
_VENDORED = os.path.join(_HERE, "meshcolors")


class CoreUnavailable(RuntimeError):
    """The compiled meshcolors package could not be imported (the message says why)."""


def _built_for(dirs):
    """Python versions of the _core modules in these package folders."""
    found = set()
    for d in dirs:
        try:
            names = os.listdir(d)
        except OSError:
            continue
        for n in names:
            m = re.match(r"_core\.cpython-(\d)(\d+)", n)
            if m:
                found.add("%s.%s" % (m.group(1), m.group(2)))
    return sorted(found)


def _package_dirs():
    dirs = [_VENDORED]
    for p in sys.path:
        d = os.path.join(p or ".", "meshcolors")
        if os.path.isdir(d):
            dirs.append(d)
    return dirs


def platform_note():
    """A sentence for platforms without a compiled core, else None."""
    machine = platform.machine().lower()
    if sys.platform.startswith("linux") and machine in ("x86_64", "amd64"):
        return None
    where = {"win32": "Windows", "darwin": "macOS"}.get(sys.platform, sys.platform)
    return ("No compiled meshcolors core exists for %s (%s) yet: this release has one for Linux x86-64 "
            "only (Blender 4.2+ with Python 3.11 or 3.13, and Debian's Blender 3.4). The add-on cannot "
            "convert here." % (where, machine or "unknown CPU"))


def explain(exc):
    """One sentence for the UI from the import failure."""
    py = "%d.%d" % sys.version_info[:2]
    text = str(exc)
    note = platform_note()
    if note:
        return note
    other = [v for v in _built_for(_package_dirs()) if v != py]
    if other and isinstance(exc, ImportError) and "_core" in text:
        return ("The compiled 'meshcolors' module was built for Python %s, but this Blender runs Python %s. "
                "Install the extension zip that matches this Blender (or rebuild with that Python)."
                % (", ".join(other), py))
    if isinstance(exc, ModuleNotFoundError):
        return ("The compiled 'meshcolors' module is missing (looked in the add-on folder and on sys.path). "
                "Install the Mesh Colors extension zip (Blender 4.2+) or the legacy zip (3.x-4.1); from a "
                "source checkout build it with scripts/build_addon.py.")
    if "undefined symbol" in text or "cannot open shared object" in text or "invalid ELF" in text:
        return ("The compiled 'meshcolors' module does not load in this Blender (Python %s): %s. "
                "Install the extension zip that matches this Blender." % (py, text))
    if isinstance(exc, ImportError):
        return ("The compiled 'meshcolors' module was built for another Python than Blender's "
                "Python %s, or is damaged: %s" % (py, text))
    return "Importing 'meshcolors' failed: %s: %s" % (type(exc).__name__, text)


ERROR = None
try:
    import meshcolors as mc
except Exception as _installed:  # noqa: BLE001 - any failure becomes the message
    mc = None
    _failure = _installed
    if os.path.isdir(_VENDORED) and os.environ.get("MESHCOLORS_ADDON_NO_VENDORED") != "1":
        try:
            from . import meshcolors as mc
        except Exception as _vendored:  # noqa: BLE001
            _failure = _vendored
    if mc is None:
        ERROR = explain(_failure)


def require():
    """The package, or raise CoreUnavailable with the sentence the panel shows."""
    if mc is None:
        raise CoreUnavailable(ERROR)
    return mc


def status():
    """(ok, message): the version and folder of the package, or why it did not import."""
    if mc is None:
        return False, ERROR
    return True, "meshcolors %s (%s)" % (mc.__version__, os.path.dirname(mc.__file__))
