#!/usr/bin/env python3
"""Build and install the Mesh Colors Blender add-on.

  python3 scripts/build_addon.py                 # dist/mesh_colors-<v>.zip (legacy, vendored core)
                                                 # + dist/mesh_colors-<v>-linux_x64.zip (extension)
                                                 #   when wheels are in dist/wheels
  python3 scripts/build_addon.py --vendor        # copy python/meshcolors (with _core*.so) into
                                                 # addon/mesh_colors/meshcolors (git-ignored)
  python3 scripts/build_addon.py --dev-install   # link addon/mesh_colors into Blender's user
                                                 # add-ons, core linked too (rebuilds picked up)
  python3 scripts/build_addon.py --install       # install the legacy zip into Blender and enable it

Two packages, one version (project(VERSION) in CMakeLists.txt, stamped into bl_info and the
manifest of what is built):
- mesh_colors-<v>.zip: the folder mesh_colors/ with bl_info and the core vendored from
  python/meshcolors (the in-tree CMake build: Debian's Python 3.11 and its OpenImageIO). For
  Blender 3.x-4.1 with the same Python (Preferences > Add-ons > Install).
- mesh_colors-<v>-linux_x64.zip: the 4.2+ extension, blender_manifest.toml at its root, the
  core as the manylinux wheels of scripts/build_wheels.sh (cp311: Blender 4.2-5.0, cp313: 5.1+)
  listed in `wheels`, platforms = ["linux-x64"]. Built by Blender's own extension tool
  (`blender_ext.py build --split-platforms`, the code behind `blender --command extension build`,
  from a bpy wheel or a Blender 4.2+ on this machine) and checked by its `validate`; where no such
  Blender is here, written in the same layout by this script (say so) and not validated.
"""
import argparse
import glob
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import zipfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ADDON = os.path.join(ROOT, "addon", "mesh_colors")
CORE = os.path.join(ROOT, "python", "meshcolors")
VENDORED = os.path.join(ADDON, "meshcolors")
IGNORE = shutil.ignore_patterns("__pycache__", "*.pyc", ".pytest_cache")


WHEELS = os.path.join(ROOT, "dist", "wheels")
PLATFORM = "linux-x64"


def version():
    """The one version number: project(meshcolors VERSION x.y.z) in CMakeLists.txt."""
    text = open(os.path.join(ROOT, "CMakeLists.txt")).read()
    return re.search(r"project\(meshcolors VERSION ([0-9][0-9.]*)", text).group(1)


def stamp_bl_info(path, v):
    text = open(path).read()
    new = re.sub(r'("version":\s*)\([^)]*\)', lambda m: m.group(1) + "(%s)" % ", ".join(v.split(".")), text, count=1)
    open(path, "w").write(new)


def stamp_manifest(path, v, wheels=None):
    """version = v; with wheels: wheels = [...] and platforms = [PLATFORM] (one line each)."""
    text = open(path).read()
    text = re.sub(r'^version\s*=.*$', 'version = "%s"' % v, text, count=1, flags=re.M)
    if wheels is not None:
        text = re.sub(r'^wheels\s*=\s*\[[^\]]*\]\s*?\n', "", text, flags=re.M)
        text = re.sub(r'^platforms\s*=\s*\[[^\]]*\]\s*?\n', "", text, flags=re.M)
        lines = 'platforms = ["%s"]\nwheels = [\n%s]\n' % (PLATFORM, "".join('  "./wheels/%s",\n' % w for w in wheels))
        text = re.sub(r'^(blender_version_min\s*=.*\n)', lambda m: m.group(1) + lines, text, count=1, flags=re.M)
    open(path, "w").write(text)


def find_ext_cli():
    """(python, blender_ext.py) of Blender's extension tool, or None. BLENDER_EXT_CLI names the
    script; else a bpy wheel's copy (scripts/setup_bpy.sh venvs), else a Blender 4.2+ install."""
    cands = []
    if os.environ.get("BLENDER_EXT_CLI"):
        cands.append(os.environ["BLENDER_EXT_CLI"])
    cache = os.environ.get("MESHCOLORS_CACHE", os.path.join(os.path.expanduser("~"), ".cache", "meshcolors"))
    pat = "bpy/*/scripts/addons_core/bl_pkg/cli/blender_ext.py"
    cands += sorted(glob.glob(os.path.join(cache, "venv-bpy*", "lib", "python3*", "site-packages", pat)))
    cands += sorted(glob.glob("/usr/share/blender/*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
    for c in cands:
        if not os.path.isfile(c):
            continue
        py = sys.executable
        if sys.version_info < (3, 11):  # it needs tomllib: the bpy venv's own Python
            venv = c.split(os.sep + "lib" + os.sep)[0]
            py = os.path.join(venv, "bin", "python")
        return py, c
    return None


def ext_cli(cli, *args):
    out = subprocess.run([cli[0], cli[1], *args], capture_output=True, text=True, timeout=300)
    if out.returncode != 0:
        sys.exit("blender_ext.py %s failed:\n%s%s" % (args[0], out.stdout[-3000:], out.stderr[-2000:]))
    return out.stdout


def core_files():
    if not os.path.isdir(CORE):
        sys.exit("python/meshcolors is missing: build the core first (cmake -S . -B build && cmake --build build)")
    so = [f for f in os.listdir(CORE) if f.startswith("_core") and f.endswith((".so", ".pyd"))]
    if not so:
        sys.exit("python/meshcolors has no compiled _core module: run 'cmake --build build' first")
    return so


def vendor(link=False):
    """Put the core package inside the add-on (copy, or a symlink for development)."""
    core_files()
    if os.path.islink(VENDORED) or os.path.isfile(VENDORED):
        os.remove(VENDORED)
    elif os.path.isdir(VENDORED):
        shutil.rmtree(VENDORED)
    if link:
        os.symlink(os.path.relpath(CORE, ADDON), VENDORED)
    else:
        shutil.copytree(CORE, VENDORED, ignore=IGNORE)
    return VENDORED


def _zip_dir(path, src, prefix):
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for dirpath, dirs, files in os.walk(src):
            dirs.sort()
            for f in sorted(files):
                full = os.path.join(dirpath, f)
                z.write(full, prefix + os.path.relpath(full, src).replace(os.sep, "/"))


def _stage(outdir, name):
    stage = os.path.join(outdir, name, "mesh_colors")
    if os.path.isdir(os.path.dirname(stage)):
        shutil.rmtree(os.path.dirname(stage))
    shutil.copytree(ADDON, stage, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "meshcolors", ".*"))
    return stage


def build_legacy(outdir):
    """mesh_colors-<v>.zip: bl_info add-on with the in-tree core vendored."""
    so = core_files()
    os.makedirs(outdir, exist_ok=True)
    v = version()
    legacy = os.path.join(outdir, "mesh_colors-%s.zip" % v)
    stage = _stage(outdir, "stage-legacy")
    stamp_bl_info(os.path.join(stage, "__init__.py"), v)
    stamp_manifest(os.path.join(stage, "blender_manifest.toml"), v)
    shutil.copytree(CORE, os.path.join(stage, "meshcolors"), ignore=IGNORE)
    _zip_dir(legacy, stage, "mesh_colors/")
    shutil.rmtree(os.path.dirname(stage))
    print("built %s (legacy add-on, Blender 3.x-4.1; core: %s, for Python %s)"
          % (legacy, ", ".join(so), sysconfig.get_python_version()))
    return legacy


def extension_wheels(wheel_dir, v):
    """The manylinux wheels of this version in wheel_dir (one per Python), newest first per tag."""
    found = {}
    for w in sorted(glob.glob(os.path.join(wheel_dir, "meshcolors-%s-cp3*-manylinux*_x86_64.whl" % v)),
                    key=os.path.getmtime, reverse=True):
        tag = os.path.basename(w).split("-")[2]
        found.setdefault(tag, w)
    return [found[t] for t in sorted(found)]


def build_extension(outdir, wheel_dir=WHEELS, require_cli=False):
    """mesh_colors-<v>-linux_x64.zip, the 4.2+ extension with the core as wheels; None (and why)
    when there are no wheels."""
    v = version()
    wheels = extension_wheels(wheel_dir, v)
    if not wheels:
        print("extension not built: no meshcolors-%s-cp3*-manylinux*.whl in %s (run scripts/build_wheels.sh)"
              % (v, wheel_dir))
        return None
    os.makedirs(outdir, exist_ok=True)
    stage = _stage(outdir, "stage-extension")
    os.makedirs(os.path.join(stage, "wheels"))
    for w in wheels:
        shutil.copy2(w, os.path.join(stage, "wheels"))
    names = [os.path.basename(w) for w in wheels]
    stamp_manifest(os.path.join(stage, "blender_manifest.toml"), v, names)
    stamp_bl_info(os.path.join(stage, "__init__.py"), v)
    path = os.path.join(outdir, "mesh_colors-%s-%s.zip" % (v, PLATFORM.replace("-", "_")))
    if os.path.exists(path):
        os.remove(path)
    cli = find_ext_cli()
    if cli is None:
        if require_cli:
            sys.exit("no Blender extension tool (blender_ext.py) here: run scripts/setup_bpy.sh 4.5")
        # The layout `blender --command extension build --split-platforms` makes: the package's
        # files at the root, the manifest with [build.generated] platforms and wheels.
        with open(os.path.join(stage, "blender_manifest.toml"), "a") as f:
            f.write('\n[build.generated]\nplatforms = ["%s"]\nwheels = [%s]\n'
                    % (PLATFORM, ", ".join('"./wheels/%s"' % n for n in names)))
        _zip_dir(path, stage, "")
        print("built %s WITHOUT Blender's extension tool (none found; not validated)" % path)
    else:
        print(ext_cli(cli, "build", "--source-dir", stage, "--output-dir", outdir, "--split-platforms").strip())
        if not os.path.isfile(path):
            sys.exit("blender_ext.py build made no %s" % path)
        print(ext_cli(cli, "validate", path).strip())
        print("built %s with Blender's extension tool %s (validated)" % (path, cli[1]))
    shutil.rmtree(os.path.dirname(stage))
    print("  wheels: %s" % ", ".join("%s (%d KiB)" % (n, os.path.getsize(w) // 1024) for n, w in zip(names, wheels)))
    return path


def build_zip(outdir, wheel_dir=WHEELS):
    return build_legacy(outdir), build_extension(outdir, wheel_dir)


def blender_python(blender, code):
    out = subprocess.run([blender, "-b", "--factory-startup", "--python-exit-code", "1", "--python-expr", code],
                         capture_output=True, text=True, timeout=300)
    if out.returncode != 0:
        sys.exit("blender failed:\n" + out.stdout[-2000:] + out.stderr[-2000:])
    return out.stdout


def user_addons_dir(blender):
    out = blender_python(blender, "import bpy,sys;print('@@'+bpy.utils.user_resource('SCRIPTS', path='addons', create=True)+'@@');"
                                  "print('@@PY'+'%d.%d' % sys.version_info[:2]+'@@')")
    path = out.split("@@")[1]
    py = out.split("@@PY")[1].split("@@")[0]
    return path, py


def check_python(py):
    so = core_files()
    tag = "cpython-%s" % py.replace(".", "")
    if not any(tag in f for f in so):
        print("WARNING: Blender runs Python %s but the core was built as %s; the add-on will show "
              "an import error. Rebuild with -DPython_EXECUTABLE=<that python>." % (py, ", ".join(so)))


def dev_install(blender, enable):
    vendor(link=True)
    addons, py = user_addons_dir(blender)
    check_python(py)
    dst = os.path.join(addons, "mesh_colors")
    if os.path.islink(dst) or os.path.isfile(dst):
        os.remove(dst)
    elif os.path.isdir(dst):
        shutil.rmtree(dst)
    os.symlink(ADDON, dst)
    print("linked %s -> %s" % (dst, ADDON))
    if enable:
        blender_python(blender, "import bpy,addon_utils;addon_utils.enable('mesh_colors', default_set=True);"
                                "bpy.ops.wm.save_userpref()")
        print("enabled mesh_colors in Blender's preferences")


def install(blender, zip_path):
    _, py = user_addons_dir(blender)
    check_python(py)
    blender_python(blender, "import bpy,addon_utils;bpy.ops.preferences.addon_install(filepath=%r, overwrite=True);"
                            "addon_utils.enable('mesh_colors', default_set=True);bpy.ops.wm.save_userpref()" % zip_path)
    print("installed and enabled %s" % zip_path)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=os.path.join(ROOT, "dist"))
    ap.add_argument("--vendor", action="store_true", help="copy the core into the add-on folder only")
    ap.add_argument("--dev-install", action="store_true", help="symlink the add-on into Blender's user add-ons")
    ap.add_argument("--install", action="store_true", help="install the built zip into Blender")
    ap.add_argument("--no-enable", action="store_true")
    ap.add_argument("--wheels", default=WHEELS, help="folder with the wheels of scripts/build_wheels.sh")
    ap.add_argument("--extension-only", action="store_true", help="build only the 4.2+ extension")
    ap.add_argument("--blender", default=os.environ.get("BLENDER", "blender"))
    a = ap.parse_args()
    if a.vendor:
        print("vendored core into %s" % vendor())
        return
    if a.dev_install:
        dev_install(a.blender, not a.no_enable)
        return
    if a.extension_only:
        if build_extension(a.out, a.wheels) is None:
            sys.exit(1)
        return
    legacy, _ = build_zip(a.out, a.wheels)
    if a.install:
        install(a.blender, legacy)


if __name__ == "__main__":
    main()
