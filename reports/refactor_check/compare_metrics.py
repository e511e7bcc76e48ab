"""Compare two evaluation metric files (intent.evaluate's metrics.json) number by number.

    python reports/refactor_check/compare_metrics.py REF.json NEW.json [--tol 0] [--ignore KEY]

Walks both JSON trees and prints every path where they differ: a number beyond --tol (absolute),
a string, a missing key or a list of another length. Exit status 0 when nothing differs.
"""
import argparse
import json
import math
import sys


def diff(a, b, path, tol, ignore, out):
    """Append (path, a, b) for each leaf where `a` and `b` differ."""
    if path and path.rsplit("/", 1)[-1] in ignore:
        return
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                if k not in ignore:
                    out.append(("%s/%s" % (path, k), a.get(k, "<missing>"), b.get(k, "<missing>")))
                continue
            diff(a[k], b[k], "%s/%s" % (path, k), tol, ignore, out)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append((path + "[len]", len(a), len(b)))
            return
        for i, (x, y) in enumerate(zip(a, b)):
            diff(x, y, "%s[%d]" % (path, i), tol, ignore, out)
    elif isinstance(a, (int, float)) and isinstance(b, (int, float)) \
            and not isinstance(a, bool) and not isinstance(b, bool):
        if math.isnan(a) and math.isnan(b):
            return
        if abs(a - b) > tol:
            out.append((path, a, b))
    elif a != b:
        out.append((path, a, b))


def count_numbers(x):
    """How many numbers a JSON tree holds."""
    if isinstance(x, dict):
        return sum(count_numbers(v) for v in x.values())
    if isinstance(x, list):
        return sum(count_numbers(v) for v in x)
    return int(isinstance(x, (int, float)) and not isinstance(x, bool))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("ref")
    ap.add_argument("new")
    ap.add_argument("--tol", type=float, default=0.0)
    ap.add_argument("--ignore", nargs="*", default=["elapsed_s"])
    a = ap.parse_args(argv)
    with open(a.ref, encoding="utf-8") as f:
        ref = json.load(f)
    with open(a.new, encoding="utf-8") as f:
        new = json.load(f)
    out = []
    diff(ref, new, "", a.tol, set(a.ignore), out)
    print("%d numbers in %s, %d in %s; %d differences (tol %g, ignoring %s)"
          % (count_numbers(ref), a.ref, count_numbers(new), a.new, len(out), a.tol,
             ", ".join(a.ignore)))
    for p, x, y in out:
        print("%s: %r vs %r" % (p, x, y))
    return 1 if out else 0


if __name__ == "__main__":
    sys.exit(main())
