"""Rewrite the build machine's Python paths baked into the ROS wheels' CMake exports.

The message wheels' ``share/*/cmake/*.cmake`` files name
``/opt/python/cp311-cp311/include/python3.11`` and
``/opt/python/cp311-cp311/lib/python3.11/site-packages``; CMake then refuses an
imported target with a non-existent include path. We point them at this venv's
Python (see shared/design/ROS2_WHEELS.md). Idempotent: a patched file no longer
contains the old prefixes.
"""
import glob
import os
import sys
import sysconfig

OLD_INCLUDE = "/opt/python/cp311-cp311/include/python3.11"
OLD_SITE = "/opt/python/cp311-cp311/lib/python3.11/site-packages"


def main(argv):
    quiet = "--quiet" in argv
    args = [a for a in argv if a != "--quiet"]
    venv = os.path.abspath(args[0] if args else sys.prefix)
    include = sysconfig.get_paths()["include"]
    site = sysconfig.get_paths(vars={"base": venv, "platbase": venv})["purelib"]
    if not os.path.isdir(include):
        sys.exit("patch_cmake_exports: Python include directory %s does not exist "
                 "(install the python3.11 headers)" % include)
    changed = 0
    for path in glob.glob(os.path.join(venv, "share", "*", "cmake", "*.cmake")):
        with open(path, encoding="utf-8", errors="surrogateescape") as f:
            text = f.read()
        if OLD_INCLUDE not in text and OLD_SITE not in text:
            continue
        text = text.replace(OLD_SITE, site).replace(OLD_INCLUDE, include)
        with open(path, "w", encoding="utf-8", errors="surrogateescape") as f:
            f.write(text)
        changed += 1
    if changed or not quiet:
        print("patch_cmake_exports: %d file(s) patched in %s" % (changed, venv))


if __name__ == "__main__":
    main(sys.argv[1:])
