#!/usr/bin/env python3
"""Checks the module layering of metabeam from the #include lines of its sources.

Usage: check_layering.py SOURCE_DIR
       check_layering.py --self-test

The library's modules are ordered; a module may include its own headers and those of the
modules before it, never of a later one:

    lti → beam → control → analysis → digital → sysid → io → study → report

metabeam/error.h (the only header directly in include/metabeam/) may be included by every
module. Headers under src/<module>/ (its private headers, src/<module>/internal/*.h) may be
included only by that module's sources; the library-wide private headers in src/internal/ only
by files under src/, and they rank with the first module. apps/, bench/ and tests/ may include
anything and are not read.

Every file under include/ and src/ is read. Each `#include "..."` line is resolved as the
compiler does (beside the including file, then include/, then src/); `#include <metabeam/...>`
is checked too, other `<...>` includes are ignored. A folder that is not a module of the order
fails the check, so that a new module is placed in the order on purpose.

Exit status 0 prints the module graph found (module → modules it uses) and the counts; exit
status 1 lists every violation as `file:line: ...` first.
"""
import os
import re
import subprocess
import sys
import tempfile

MODULES = ["lti", "beam", "control", "analysis", "digital", "sysid", "io", "study", "report"]
RANK = {name: index for index, name in enumerate(MODULES)}
# Headers directly in include/metabeam/ that every module may include.
SHARED_HEADERS = {"error.h"}
# The library-wide private headers of src/internal/ (a pseudo-module for the graph).
LIBRARY_INTERNAL = "internal"
SOURCE_SUFFIXES = (".h", ".hh", ".hpp", ".inl", ".ipp", ".cc", ".cpp", ".cxx")
INCLUDE_LINE = re.compile(r'^\s*#\s*include\s*([<"])([^>"]+)[>"]')


class Placement:
    """Where a file sits: its module (or None), and who may include it."""

    def __init__(self, module, private_to=None, shared=False, problem=None):
        self.module = module  # a name of MODULES, LIBRARY_INTERNAL, or None
        self.private_to = private_to  # None: public; a module name; or LIBRARY_INTERNAL (src/)
        self.shared = shared  # includable by every module
        self.problem = problem  # why the file has no place in the order, or None


def place(rel):
    """The Placement of a file given by its path relative to the source root ('/' separated)."""
    parts = rel.split("/")
    if parts[0] == "include":
        if len(parts) < 3 or parts[1] != "metabeam":
            return Placement(None, problem="is outside include/metabeam/")
        if len(parts) == 3:
            if parts[2] in SHARED_HEADERS:
                return Placement(None, shared=True)
            return Placement(None, problem="sits directly in include/metabeam/ but is not one of "
                             "the shared headers (" + ", ".join(sorted(SHARED_HEADERS)) + ")")
        if parts[2] not in RANK:
            return Placement(None, problem=f"is in the unknown module folder "
                             f"include/metabeam/{parts[2]}/")
        return Placement(parts[2])
    if parts[0] == "src":
        if len(parts) < 3:
            return Placement(None, problem="sits directly in src/, outside every module")
        if parts[1] == LIBRARY_INTERNAL:
            return Placement(LIBRARY_INTERNAL, private_to=LIBRARY_INTERNAL)
        if parts[1] not in RANK:
            return Placement(None, problem=f"is in the unknown module folder src/{parts[1]}/")
        return Placement(parts[1], private_to=parts[1])
    return Placement(None, problem="is outside include/ and src/")


def rank(module):
    """Position in the order; the library-wide private headers rank with the first module."""
    return 0 if module == LIBRARY_INTERNAL else RANK[module]


def resolve(root, rel_file, target, quoted):
    """The path (relative to root) that an include names, or None if no such file exists."""
    bases = []
    if quoted:
        bases.append(os.path.dirname(rel_file))
    bases += ["include", "src"] if quoted else ["include"]
    for base in bases:
        candidate = os.path.normpath(os.path.join(base, target)).replace(os.sep, "/")
        if candidate.startswith("../"):
            continue
        if os.path.isfile(os.path.join(root, candidate)):
            return candidate
    return None


def source_files(root):
    """Every C++ file under include/ and src/, relative to root, sorted."""
    found = []
    for top in ("include", "src"):
        for folder, dirs, files in os.walk(os.path.join(root, top)):
            dirs.sort()
            for name in sorted(files):
                if name.endswith(SOURCE_SUFFIXES):
                    path = os.path.join(folder, name)
                    found.append(os.path.relpath(path, root).replace(os.sep, "/"))
    return found


def check(root):
    """Reads the tree at root. Returns (violations, graph, file count, include count)."""
    violations = []
    graph = {}
    files = source_files(root)
    include_count = 0
    unplaced_folders = set()
    for rel in files:
        where = place(rel)
        if where.problem:
            # One line per unknown module folder, one per other misplaced file.
            folder = "/".join(rel.split("/")[:3 if rel.startswith("include/") else 2]) + "/"
            key = folder if "unknown module folder" in where.problem else rel
            if key not in unplaced_folders:
                unplaced_folders.add(key)
                name = folder.rstrip("/").split("/")[-1]
                if key == folder:
                    violations.append(f"{folder}: unknown module '{name}'; place it in the "
                                      f"module order of tests/architecture/check_layering.py")
                else:
                    violations.append(f"{rel}: {where.problem}")
        if where.module is not None:
            graph.setdefault(where.module, set())
        with open(os.path.join(root, rel), encoding="utf-8", errors="replace") as f:
            lines = f.readlines()
        for number, line in enumerate(lines, start=1):
            match = INCLUDE_LINE.match(line)
            if not match:
                continue
            quoted = match.group(1) == '"'
            target = match.group(2).strip()
            if not quoted and not target.startswith("metabeam/"):
                continue
            include_count += 1
            shown = f'"{target}"' if quoted else f"<{target}>"
            header = resolve(root, rel, target, quoted)
            if header is None:
                if target.startswith("metabeam/"):
                    header = "include/" + target  # a header that is not (yet) in the tree
                else:
                    violations.append(f"{rel}:{number}: includes {shown}, which is no file under "
                                      f"include/ or src/")
                    continue
            what = place(header)
            if what.problem:
                violations.append(f"{rel}:{number}: includes {shown}, which {what.problem}")
                continue
            if what.shared:
                continue
            user = where.module
            if what.private_to == LIBRARY_INTERNAL and what.module == LIBRARY_INTERNAL:
                if not rel.startswith("src/"):
                    violations.append(f"{rel}:{number}: {user or 'a file outside the modules'} "
                                      f"includes {header}, private to src/")
                    continue
            elif what.private_to is not None:
                if user != what.private_to or not rel.startswith("src/"):
                    violations.append(f"{rel}:{number}: {user or 'a file outside the modules'} "
                                      f"includes {header}, private to {what.private_to}")
                    continue
            if user is None:
                continue  # the file itself was already reported as misplaced
            if what.module != user:
                graph[user].add(what.module)
            if rank(what.module) > rank(user):
                violations.append(f"{rel}:{number}: {user} includes {target} of {what.module}")
    return violations, graph, len(files), include_count


def graph_lines(graph):
    """The module graph, one module a line, in the order (unknown folders are not in it)."""
    order = [LIBRARY_INTERNAL] + MODULES
    lines = []
    for module in order:
        if module not in graph:
            continue
        uses = sorted(graph[module], key=lambda m: order.index(m))
        label = "src/internal" if module == LIBRARY_INTERNAL else module
        named = ["src/internal" if m == LIBRARY_INTERNAL else m for m in uses]
        lines.append(f"  {label} → {', '.join(named) if named else '(nothing)'}")
    return lines


def run(root):
    """Checks root and prints the outcome; returns the exit status."""
    if not os.path.isdir(os.path.join(root, "include")) or not os.path.isdir(
            os.path.join(root, "src")):
        print(f"check_layering.py: {root} has no include/ and src/ folders", file=sys.stderr)
        return 2
    violations, graph, file_count, include_count = check(root)
    for violation in violations:
        print(violation)
    print("module graph (module → modules it uses):")
    print("\n".join(graph_lines(graph)))
    noun = "violation" if len(violations) == 1 else "violations"
    print(f"{file_count} files, {include_count} includes, {len(violations)} {noun}")
    return 1 if violations else 0


def write(root, rel, *includes):
    """Writes a small header or source file whose body is the given include lines."""
    path = os.path.join(root, rel)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w", encoding="utf-8") as f:
        f.write("#pragma once\n" if rel.endswith(".h") else "")
        f.write("#include <vector>\n")
        for include in includes:
            f.write(f"#include {include}\n")


def self_test():
    """Runs the check on small trees with known faults; exit 0 iff exactly those are found."""
    failures = []

    def expect(label, root, status, lines):
        result = subprocess.run([sys.executable, os.path.abspath(__file__), root],
                                capture_output=True, text=True)
        found = [line for line in result.stdout.splitlines() if line.startswith(("include/",
                                                                                  "src/"))]
        if result.returncode != status or found != lines:
            failures.append(f"{label}: expected exit {status} with {lines}; got exit "
                            f"{result.returncode} with {found}\n{result.stdout}{result.stderr}")

    with tempfile.TemporaryDirectory(prefix="check_layering_") as root:
        write(root, "include/metabeam/error.h")
        write(root, "include/metabeam/lti/x.h", '"metabeam/error.h"')
        write(root, "include/metabeam/control/c.h", "<metabeam/lti/x.h>")
        write(root, "include/metabeam/io/f.h", '"metabeam/control/c.h"')
        write(root, "include/metabeam/study/s.h", '"metabeam/io/f.h"')
        write(root, "include/metabeam/report/report.h", '"metabeam/study/s.h"')
        write(root, "src/internal/lu.h", '"metabeam/lti/x.h"')
        write(root, "src/io/internal/p.h", '"metabeam/io/f.h"')
        write(root, "src/lti/x.cc", '"metabeam/lti/x.h"', '"internal/lu.h"')
        write(root, "src/io/f.cc", '"metabeam/io/f.h"', '"io/internal/p.h"', '"internal/p.h"')
        write(root, "src/report/r.cc", '"metabeam/report/report.h"')
        expect("clean tree", root, 0, [])

        # One back-edge (lti → report) and one private header used by another module.
        write(root, "include/metabeam/lti/x.h", '"metabeam/error.h"', '"metabeam/report/report.h"')
        write(root, "src/report/r.cc", '"metabeam/report/report.h"', '"io/internal/p.h"')
        expect("injected faults", root, 1, [
            "include/metabeam/lti/x.h:4: lti includes metabeam/report/report.h of report",
            "src/report/r.cc:3: report includes src/io/internal/p.h, private to io",
        ])

        # A module folder outside the order.
        write(root, "include/metabeam/lti/x.h", '"metabeam/error.h"')
        write(root, "src/report/r.cc", '"metabeam/report/report.h"')
        write(root, "include/metabeam/extras/e.h", '"metabeam/lti/x.h"')
        expect("unknown module", root, 1, [
            "include/metabeam/extras/: unknown module 'extras'; place it in the module order "
            "of tests/architecture/check_layering.py",
        ])
    for failure in failures:
        print(failure)
    print("self-test:", "failed" if failures else "the check reports exactly the injected faults")
    return 1 if failures else 0


def main(argv):
    if len(argv) == 2 and argv[1] == "--self-test":
        return self_test()
    if len(argv) != 2:
        print(__doc__.split("\n\n")[1], file=sys.stderr)
        return 2
    return run(argv[1])


if __name__ == "__main__":
    sys.exit(main(sys.argv))
