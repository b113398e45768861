#!/usr/bin/env python3
"""Checks that every document the sources cite is in the repository.

Usage: check_citations.py SOURCE_DIR
       check_citations.py --self-test

Scans every text file of SOURCE_DIR (the files git tracks, plus new files git does not ignore,
when SOURCE_DIR is the top of a git checkout; otherwise every file below it, skipping build/,
out/, node_modules/ and .git/) and reports, as file:line, each citation that does not resolve:

- a mention of one of the three documents of the project's early layout (the reference, style
  and design pages that lived outside the repository), by its file name, or the reference cited
  by section ("... §N");
- a relative path ending in .md (e.g. docs/frf-files.md) that exists neither relative to
  SOURCE_DIR nor relative to the citing file's folder (URLs and absolute paths are not checked);
- a section of docs/theory.md ("docs/theory.md §4.3", "theory.md §2–3", "§6 and §10") that is
  not the number of one of its headings.

Exits 0 and prints "N files checked, 0 bad citations" when all resolve, else lists them and
exits 1. --self-test builds temporary trees with known good and bad citations and checks that
exactly the bad ones are reported. Only the Python standard library is used.
"""
import os
import re
import subprocess
import sys
import tempfile

SKIPPED_DIRS = {"build", "out", "node_modules", ".git"}
# Inputs for the fuzzers: mutated copies of project and data files, not documents.
SKIPPED_PREFIXES = ("tests/fuzz/corpus/", "tests/fuzz/open_findings/", "tests/data/fuzz_findings/")
THEORY = "docs/theory.md"
SELF = "tests/docs/check_citations.py"

# The old documents' names are assembled here so that this file does not cite them itself.
_OLD = ("REFER" + "ENCE", "STY" + "LE", "DES" + "IGN")
OLD_DOCUMENT = re.compile(r"\b(?:%s)\.md\b|\b%s[ \t]*(?:§[ \t]*\d[\d.–-]*|section[ \t]+\d+)" %
                          ("|".join(_OLD), _OLD[0]))

# A relative path ending in .md: not preceded by a path or word character (so the tail of an
# absolute path or a URL never starts a match), and not followed by more of a name.
MD_PATH = re.compile(r"(?<![\w/.~-])((?:\.{1,2}/)?(?:[\w.-]+/)*[\w.-]*[\w-]\.md)(?![\w-]|\.\w)")

# A section number, a range of them, or a list: "§4", "§4.3", "§2–3", "§2, §3 and §10".
_NUMBER = r"\d+(?:\.\d+)*"
_ITEM = r"§[ \t]*%s(?:[ \t]*[–-][ \t]*§?[ \t]*%s)?" % (_NUMBER, _NUMBER)
# Between "theory.md" and its first "§" there may be a line break with a comment leader.
THEORY_SECTIONS = re.compile(
    r"theory\.md(?:[ \t]|\n[ \t]*(?://+|#+|\*|;+)?)*(%s(?:(?:[ \t]*,[ \t]*(?:and[ \t]+)?|"
    r"[ \t]+and[ \t]+|[ \t]+or[ \t]+)%s)*)" % (_ITEM, _ITEM))
HEADING = re.compile(r"^#{1,6}[ \t]+(%s)\.?(?=[ \t])" % _NUMBER, re.MULTILINE)


def list_files(root):
    """The files to scan, as paths relative to root."""
    try:
        top = subprocess.run(["git", "-C", root, "rev-parse", "--show-toplevel"],
                             capture_output=True, text=True, check=True).stdout.strip()
        if os.path.realpath(top) == os.path.realpath(root):
            out = subprocess.run(["git", "-C", root, "ls-files", "-z", "--cached", "--others",
                                  "--exclude-standard"], capture_output=True, check=True).stdout
            names = sorted(set(p for p in out.decode("utf-8", "replace").split("\0") if p))
            return [p for p in names if os.path.isfile(os.path.join(root, p)) and
                    not p.startswith(SKIPPED_PREFIXES)]
    except (OSError, subprocess.CalledProcessError):
        pass
    files = []
    for folder, dirs, names in os.walk(root):
        dirs[:] = sorted(d for d in dirs if d not in SKIPPED_DIRS)
        for name in sorted(names):
            path = os.path.join(folder, name)
            rel = os.path.relpath(path, root)
            if os.path.isfile(path) and not rel.replace(os.sep, "/").startswith(SKIPPED_PREFIXES):
                files.append(rel)
    return files


def read_text(path):
    """The file's text, or None for a binary file."""
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError:
        return None
    if b"\0" in data[:8192]:
        return None
    return data.decode("utf-8", "replace")


def theory_sections(root):
    """The section numbers of docs/theory.md's headings (empty if it is missing)."""
    text = read_text(os.path.join(root, THEORY))
    return set(HEADING.findall(text)) if text else set()


def line_of(text, offset):
    return text.count("\n", 0, offset) + 1


def is_url_or_absolute(text, start, end):
    """Whether the match lies inside a URL (or another scheme:/ address)."""
    left = start
    while left > 0 and not text[left - 1].isspace() and text[left - 1] not in "(<[\"'`":
        left -= 1
    word = text[left:end]
    return "://" in word or word.startswith(("www.", "mailto:"))


def check_file(root, rel, text, sections):
    """The bad citations of one file, as (line, message) pairs."""
    bad = []
    for m in OLD_DOCUMENT.finditer(text):
        bad.append((line_of(text, m.start()),
                    f"cites '{m.group(0)}', which is not part of the repository"))
    folder = os.path.dirname(rel)
    for m in MD_PATH.finditer(text):
        path = m.group(1)
        if is_url_or_absolute(text, m.start(1), m.end(1)):
            continue
        if os.path.basename(path)[:-3] in _OLD:
            continue  # already reported above
        if not (os.path.isfile(os.path.join(root, path)) or
                os.path.isfile(os.path.join(root, folder, path))):
            bad.append((line_of(text, m.start(1)), f"cites '{path}', which does not exist"))
    for m in THEORY_SECTIONS.finditer(text):
        for number in re.findall(_NUMBER, m.group(1)):
            if number not in sections:
                bad.append((line_of(text, m.start(1)),
                            f"cites {THEORY} §{number}, which has no such section"))
    return bad


def check_tree(root):
    """(files checked, ["file:line: message", ...]) for the tree at root."""
    sections = theory_sections(root)
    checked, problems = 0, []
    for rel in list_files(root):
        # This file's own examples of citations are not citations.
        if rel.replace(os.sep, "/") == SELF or \
                os.path.realpath(os.path.join(root, rel)) == os.path.realpath(__file__):
            continue
        text = read_text(os.path.join(root, rel))
        if text is None:
            continue
        checked += 1
        for line, message in check_file(root, rel, text, sections):
            problems.append(f"{rel}:{line}: {message}")
    return checked, problems


def write(root, rel, text):
    path = os.path.join(root, rel)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)


def self_test():
    """Builds trees with known citations and checks the report. Returns the failures."""
    failures = []
    old = _OLD[0] + ".md"
    missing = "docs/" + "no-such-page" + ".md"
    theory = ("# Theory\n\n## 1. The system\n\n### 1.2 Signals\n\n## 2. Beams\n\n"
              "## 10. Defaults\n")
    good = ("See docs/theory.md §1.2 and §10, docs/theory.md §1–2, the theory.md\n"
            "/// §2 of the next line, [the page](other.md), ./README.md and\n"
            "https://example.org/any/where.md, www.example.org/notes.md and /abs/olute.md;\n"
            "docs/design/NNNN-*.md.\n")
    cases = [
        # (name, files, expected "file:line" of the bad citations)
        ("a bad section", {"src/a.h": "// docs/theory.md §1.2 is fine\n// docs/theory.md §7\n"},
         {"src/a.h:2"}),
        ("a missing page", {"src/b.cc": "// fine: docs/theory.md\n// see " + missing + "\n"},
         {"src/b.cc:2"}),
        ("an old document", {"src/c.py": "# " + old + " section 2\n# docs/theory.md §2\n"},
         {"src/c.py:1"}),
        ("the old reference by section", {"src/d.h": "// ok\n// (" + _OLD[0] + " §4)\n"},
         {"src/d.h:2"}),
        ("a range past the end", {"src/e.h": "// docs/theory.md §2–3\n"}, {"src/e.h:1"}),
    ]
    for name, files, expected in cases:
        with tempfile.TemporaryDirectory() as root:
            write(root, THEORY, theory)
            write(root, "README.md", "# Readme\n")
            write(root, "docs/other.md", good)
            write(root, "docs/README.md", "# Docs\n")
            # Skipped folders are not scanned.
            write(root, "build/generated.md", "docs/theory.md §99\n")
            write(root, "node_modules/pkg/README.md", "see " + missing + "\n")
            for rel, text in files.items():
                write(root, rel, text)
            checked, problems = check_tree(root)
            found = {":".join(p.split(":")[:2]) for p in problems}
            if found != expected:
                failures.append(f"{name}: expected {sorted(expected)}, got {problems}")
            if checked != 4 + len(files):
                failures.append(f"{name}: checked {checked} files, expected {4 + len(files)}")
    # In a git checkout only the files git knows (tracked or not ignored) are scanned.
    try:
        with tempfile.TemporaryDirectory() as root:
            subprocess.run(["git", "init", "-q", root], check=True, capture_output=True)
            write(root, THEORY, theory)
            write(root, ".gitignore", "/ignored/\n")
            write(root, "ignored/x.md", "docs/theory.md §5\n")
            write(root, "src/f.h", "// docs/theory.md §2\n// docs/theory.md §3\n")
            subprocess.run(["git", "-C", root, "add", THEORY, ".gitignore"], check=True,
                           capture_output=True)
            checked, problems = check_tree(root)
            found = {":".join(p.split(":")[:2]) for p in problems}
            if found != {"src/f.h:2"} or checked != 3:
                failures.append(f"git checkout: expected ['src/f.h:2'] of 3 files, got "
                                f"{problems} of {checked}")
    except (OSError, subprocess.CalledProcessError):
        print("self-test: git not available, the checkout case was skipped")
    return failures


def main(argv):
    if len(argv) == 2 and argv[1] == "--self-test":
        failures = self_test()
        for f in failures:
            print("self-test failed:", f)
        if failures:
            return 1
        print("self-test: the bad citations and only those were reported")
        return 0
    if len(argv) != 2 or not os.path.isdir(argv[1]):
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    checked, problems = check_tree(argv[1])
    for p in problems:
        print(p)
    print(f"{checked} files checked, {len(problems)} bad citations")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
