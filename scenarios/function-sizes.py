#!/usr/bin/env python3
"""The longest functions of the tree's C++ sources, by lines from the
signature's first line to the closing brace (a brace-matching reading, no
compiler: it skips strings, characters and comments).

  usage: scenarios/function-sizes.py [--top N] [ROOT]   (default 15, .)
"""
import os
import re
import sys

SKIP = {"build", "build-asan", "build-tsan", "build-debug", ".git", "out"}
CONTROL = re.compile(r"^\s*(if|for|while|switch|catch|do|else|return|namespace|struct|class|enum|union)\b")


def strip(text):
    """The text with strings, characters and comments blanked (lines kept)."""
    out, i, n = [], 0, len(text)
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
        elif text.startswith('R"', i):
            m = re.match(r'R"([^(]*)\(', text[i:])
            end = text.find(")" + (m.group(1) if m else "") + '"', i)
            j = n if end < 0 else end + len(m.group(1) if m else "") + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif c in "\"'":
            j = i + 1
            while j < n and text[j] != c:
                j += 2 if text[j] == "\\" else 1
            out.append(" " * (j + 1 - i))
            i = j + 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def functions(path):
    text = strip(open(path, encoding="utf-8", errors="replace").read())
    lines = text.split("\n")
    depth, found, stack = 0, [], []
    for number, line in enumerate(lines, 1):
        for pos, c in enumerate(line):
            if c == "{":
                # A function body opens where the text before it (this line and
                # the ones above, back to a ; { or }) ends in a parameter list.
                head = "\n".join(lines[max(0, number - 8):number - 1] + [line[:pos]])
                head = re.split(r"[;{}]", head)[-1]
                is_fn = re.search(r"\)\s*(const|override|final|noexcept|->[^{]*|\s)*$", head) and \
                    not CONTROL.match(head.strip()) and "=" not in head.split("(")[0]
                name = None
                if is_fn:
                    m = re.search(r"([\w:~<>]+)\s*\(", head)
                    name = m.group(1) if m else "?"
                    start = number - (head.count("\n"))
                    while start < number and not lines[start - 1].strip():
                        start += 1
                stack.append((name, start if is_fn else number))
                depth += 1
            elif c == "}" and stack:
                name, start = stack.pop()
                depth -= 1
                if name and not any(s[0] for s in stack):
                    found.append((number - start + 1, name, start))
    return found


def main():
    args = sys.argv[1:]
    top = 15
    if args[:1] == ["--top"]:
        top, args = int(args[1]), args[2:]
    root = args[0] if args else "."
    rows = []
    for d, dirs, files in os.walk(root):
        dirs[:] = [x for x in dirs if x not in SKIP]
        for f in files:
            if f.endswith((".cpp", ".h")):
                p = os.path.join(d, f)
                rows += [(n, name, os.path.relpath(p, root), line) for n, name, line in functions(p)]
    rows.sort(reverse=True)
    print("| lines | function | file:line |\n|---|---|---|")
    for n, name, path, line in rows[:top]:
        print(f"| {n} | `{name}` | {path}:{line} |")


if __name__ == "__main__":
    main()
