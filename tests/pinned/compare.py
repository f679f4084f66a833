#!/usr/bin/env python3
"""Compare two pins written by tests/pinned/pin.sh, number by number.

    tests/pinned/compare.py OLD NEW [--rtol R] [--atol A] [--max-report N] [--allow-added]

Every <command>.exit and every *.json file of OLD is compared with the file of the same name in
NEW. Numbers agree when |a - b| <= max(RTOL * max(|a|, |b|), ATOL) (defaults 1e-12 relative and
an absolute floor of 1e-300, so that two tiny numbers of different sign still differ); integers,
strings, booleans and nulls must be equal; objects must have the same keys, arrays the same
length. Fields that legitimately differ between two builds or two runs are ignored: the tool
name and version, timings (compute_ms and the like) and output paths; `case_file` is compared by
its file name only. Each difference is printed with its path (file: key.key[index]) and both
values. Files present in NEW only are listed and count as differences unless --allow-added (a
command that now accepts a case it refused before). Exit status: 0 identical within tolerance,
1 differences, 2 usage error.

Python 3 standard library only.
"""

import argparse
import json
import math
import os
import sys

DEFAULT_RTOL = 1e-12
DEFAULT_ATOL = 1e-300
DEFAULT_MAX_REPORT = 200

# Keys whose values legitimately differ between builds or runs (any nesting level).
IGNORED_KEYS = {
    "tool",  # tool name
    "version",  # tool version
    "compute_ms",  # timings
    "elapsed_ms",
    "elapsed_s",
    "wall_ms",
    "wall_s",
    "out_dir",  # output paths
    "output_dir",
}
# Keys holding a path whose file name alone is compared.
BASENAME_KEYS = {"case_file"}


class Differences:
    def __init__(self, max_report):
        self.count = 0
        self.max_report = max_report

    def add(self, where, old, new):
        self.count += 1
        if self.count <= self.max_report:
            print(f"{where}: {short(old)} -> {short(new)}")
        elif self.count == self.max_report + 1:
            print("... (more differences; raise --max-report to see them)")


def short(value, limit=120):
    text = json.dumps(value, ensure_ascii=False) if not isinstance(value, str) else repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def is_number(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def numbers_agree(a, b, rtol, atol):
    if isinstance(a, int) and isinstance(b, int):
        return a == b
    a, b = float(a), float(b)
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    if math.isinf(a) or math.isinf(b):
        return a == b
    # |a - b| <= max(rtol max(|a|, |b|), atol)
    return abs(a - b) <= max(rtol * max(abs(a), abs(b)), atol)


def compare(old, new, where, diffs, rtol, atol):
    if is_number(old) and is_number(new):
        if not numbers_agree(old, new, rtol, atol):
            diffs.add(where, old, new)
        return
    if type(old) is not type(new):
        diffs.add(where, old, new)
        return
    if isinstance(old, dict):
        for key in sorted(set(old) | set(new)):
            if key in IGNORED_KEYS:
                continue
            path = f"{where}.{key}"
            if key not in new:
                diffs.add(path + " (missing in NEW)", old[key], None)
            elif key not in old:
                diffs.add(path + " (added in NEW)", None, new[key])
            elif key in BASENAME_KEYS and isinstance(old[key], str) and isinstance(new[key], str):
                if os.path.basename(old[key]) != os.path.basename(new[key]):
                    diffs.add(path, old[key], new[key])
            else:
                compare(old[key], new[key], path, diffs, rtol, atol)
    elif isinstance(old, list):
        if len(old) != len(new):
            diffs.add(f"{where} (length {len(old)} -> {len(new)})", old, new)
        for i, (a, b) in enumerate(zip(old, new)):
            compare(a, b, f"{where}[{i}]", diffs, rtol, atol)
    elif old != new:
        diffs.add(where, old, new)


def parse_json_constants(text):
    """JSON, accepting the NaN/Infinity spellings Python's json writes and reads."""
    return json.loads(text)


def compared_files(root):
    out = []
    for dirpath, _dirs, files in os.walk(root):
        for f in files:
            if f.endswith(".json") or f.endswith(".exit"):
                out.append(os.path.relpath(os.path.join(dirpath, f), root))
    return sorted(out)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old")
    parser.add_argument("new")
    parser.add_argument("--rtol", type=float, default=DEFAULT_RTOL)
    parser.add_argument("--atol", type=float, default=DEFAULT_ATOL)
    parser.add_argument("--max-report", type=int, default=DEFAULT_MAX_REPORT)
    parser.add_argument("--allow-added", action="store_true")
    args = parser.parse_args()
    for d in (args.old, args.new):
        if not os.path.isdir(d):
            print(f"error: {d} is not a directory", file=sys.stderr)
            return 2

    diffs = Differences(args.max_report)
    old_files = compared_files(args.old)
    new_files = set(compared_files(args.new))
    if not old_files:
        print(f"error: {args.old} holds no pinned results", file=sys.stderr)
        return 2
    for rel in old_files:
        new_path = os.path.join(args.new, rel)
        if rel not in new_files:
            diffs.add(f"{rel} (missing in NEW)", "present", None)
            continue
        with open(os.path.join(args.old, rel), encoding="utf-8") as f:
            old_text = f.read()
        with open(new_path, encoding="utf-8") as f:
            new_text = f.read()
        if rel.endswith(".exit"):
            if old_text.strip() != new_text.strip():
                diffs.add(f"{rel} (exit code)", old_text.strip(), new_text.strip())
            continue
        try:
            old = parse_json_constants(old_text)
        except ValueError as e:
            diffs.add(f"{rel} (OLD is not JSON: {e})", None, None)
            continue
        try:
            new = parse_json_constants(new_text)
        except ValueError as e:
            diffs.add(f"{rel} (NEW is not JSON: {e})", None, None)
            continue
        compare(old, new, f"{rel}: $", diffs, args.rtol, args.atol)
    added = sorted(new_files - set(old_files))
    for rel in added:
        if args.allow_added:
            print(f"{rel}: added in NEW (allowed)")
        else:
            diffs.add(f"{rel} (added in NEW)", None, "present")

    print(
        f"{len(old_files)} files compared (rtol {args.rtol:g}, atol {args.atol:g}): "
        f"{diffs.count} difference(s)"
    )
    return 1 if diffs.count else 0


if __name__ == "__main__":
    sys.exit(main())
