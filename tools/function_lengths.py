#!/usr/bin/env python3
"""Lists the C++ functions of the given files with their lengths in lines.

    tools/function_lengths.py [--over N] FILE...

A function is a brace block at namespace level (or a member defined in a
class body) whose opening brace follows a closing parenthesis, perhaps with
qualifiers between (const, noexcept, override, a trailing return type, a
constructor's initializer list). Lambdas and local blocks count toward the
function that holds them. Comments, strings and character literals are blanked
before the braces are counted, raw strings included.

Prints `LINES FILE:FIRST NAME` for each function, longest first; with --over N
only those longer than N lines, and exits 1 if there is any (the limit the
project keeps in model/, io/, solver/ and pipeline/, see docs/architecture.md).
"""
import argparse
import re
import sys


def blank_literals(text):
    """Replaces comments and literals by spaces, keeping the newlines."""
    out = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif c == "R" and text.startswith('R"', i) and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_")):
            k = text.find("(", i + 2)
            delim = text[i + 2:k]
            end = text.find(")" + delim + '"', k)
            j = n if end < 0 else end + len(delim) + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif c in "\"'":
            if c == "'" and i > 0 and text[i - 1].isalnum():  # a digit separator: 1'000
                out.append(c)
                i += 1
                continue
            j = i + 1
            while j < n and text[j] != c and text[j] != "\n":
                j += 2 if text[j] == "\\" else 1
            j = min(j + 1, n)
            out.append(" " * (j - i))
            i = j
        else:
            out.append(c)
            i += 1
    return "".join(out)


HEAD = re.compile(r"\)\s*(const|noexcept|override|final|mutable|&|&&|->\s*[\w:<>,\s\*&]+|\s)*$")
INIT_LIST = re.compile(r"\)\s*:\s*[\w:]+\s*[\({]")
NAME = re.compile(r"([~\w:]+(?:operator\s*[^\s(]+)?)\s*\($")


def functions(path):
    text = blank_literals(open(path, encoding="utf-8").read())
    found = []
    # Stack of (kind, start offset): kind is 'scope' for namespace / class /
    # struct / extern bodies, 'func' for a function, 'block' otherwise.
    stack = []
    for m in re.finditer(r"[{}]", text):
        pos = m.start()
        if m.group() == "{":
            if any(kind != "scope" for kind, _ in stack):
                stack.append(("block", pos))
                continue
            before = text[max(0, text.rfind(";", 0, pos), text.rfind("}", 0, pos), text.rfind("{", 0, pos)) + 1:pos]
            flat = " ".join(before.split())
            if re.search(r"\b(namespace|class|struct|union|enum)\b[^()]*$", flat) or flat.startswith("extern"):
                stack.append(("scope", pos))
            elif HEAD.search(flat) or INIT_LIST.search(flat):
                stack.append(("func", pos))
            else:
                stack.append(("block", pos))
        else:
            if not stack:
                continue
            kind, start = stack.pop()
            if kind != "func" or any(k != "scope" for k, _ in stack):
                continue
            before = text[:start]
            head_start = max(before.rfind(";"), before.rfind("}"), before.rfind("{")) + 1
            head = before[head_start:]
            paren = head.find("(")
            name = head[:paren].split()[-1] if paren > 0 and head[:paren].split() else "?"
            first = text.count("\n", 0, head_start + len(head) - len(head.lstrip())) + 1
            last = text.count("\n", 0, pos) + 1
            found.append((last - first + 1, path, first, name))
    return found


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--over", type=int, default=None)
    parser.add_argument("files", nargs="+")
    args = parser.parse_args()
    rows = []
    for path in args.files:
        rows.extend(functions(path))
    rows.sort(key=lambda r: (-r[0], r[1], r[2]))
    if args.over is not None:
        rows = [r for r in rows if r[0] > args.over]
    for lines, path, first, name in rows:
        print(f"{lines} {path}:{first} {name}")
    return 1 if args.over is not None and rows else 0


if __name__ == "__main__":
    sys.exit(main())
