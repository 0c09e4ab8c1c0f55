#!/usr/bin/env python3
"""Checks that every repository path a document names exists.

    tools/check_doc_paths.py ROOT DOC...

A path is a word like `solver/weight_fit.h`, `pipeline/viewer/` or
`tools/blender/skinfit_blender.py`: it starts with one of the repository's
top-level folders (or is a top-level file such as README.md) and names a file
or folder below ROOT. Paths under build/ (made by the build) and globs are
not checked. Prints each missing path with the document and line, and exits
1 if there is any.
"""
import os
import re
import sys

TOP = ("model", "io", "solver", "pipeline", "cli", "python", "tests", "tools", "docs", "fixtures", "bench", "fuzz",
       "scripts", ".ci")
FILES = ("README.md", "CMakeLists.txt")
WORD = re.compile(r"(?<![\w./-])((?:%s)/[\w./-]*[\w/])" % "|".join(re.escape(t) for t in TOP))


def main():
    root, docs = sys.argv[1], sys.argv[2:]
    missing = 0
    checked = 0
    for doc in docs:
        with open(doc, encoding="utf-8") as f:
            for number, line in enumerate(f, 1):
                for m in WORD.finditer(line):
                    path = m.group(1).rstrip(".")
                    if "*" in path or path.startswith("build/"):
                        continue
                    checked += 1
                    if not os.path.exists(os.path.join(root, path)):
                        print(f"{doc}:{number}: {path} does not exist")
                        missing += 1
                for name in FILES:
                    if name in line and not os.path.exists(os.path.join(root, name)):
                        print(f"{doc}:{number}: {name} does not exist")
                        missing += 1
    print(f"{checked} paths checked in {len(docs)} documents, {missing} missing")
    return 1 if missing else 0


if __name__ == "__main__":
    sys.exit(main())
