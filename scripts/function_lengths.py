"""The longest functions of the workspace's library code, by lines from `fn` to its closing brace.

    python3 scripts/function_lengths.py [N] [crates/<crate>/src ...]

Test code is left out (files named `tests.rs`, and a file's text from `#[cfg(test)]` on, where the
project keeps its unit tests). Braces inside string and character literals and comments are
skipped, so a `format!("{}")` does not count as a block. Prints N (default 15) rows:
lines, file:line, name.
"""
import pathlib
import re
import sys

FN = re.compile(r"\bfn\s+([A-Za-z_][A-Za-z_0-9]*)")


def code_mask(text):
    """`text` with comments, strings and char literals blanked (same length, newlines kept)."""
    out = list(text)
    i, n = 0, len(text)

    def blank(a, b):
        for k in range(a, b):
            if out[k] != "\n":
                out[k] = " "

    while i < n:
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            blank(i, j)
            i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            blank(i, j)
            i = j
        elif text[i] == '"' or text.startswith('r"', i) or text.startswith('r#"', i):
            if text[i] == "r":
                hashes = len(text[i + 1 :]) - len(text[i + 1 :].lstrip("#"))
                end = '"' + "#" * hashes
                j = text.find(end, i + 2 + hashes)
                j = n if j < 0 else j + len(end)
            else:
                j = i + 1
                while j < n and text[j] != '"':
                    j += 2 if text[j] == "\\" else 1
                j += 1
            blank(i, j)
            i = j
        elif text[i] == "'" and re.match(r"'(\\.|[^\\'])'", text[i : i + 4] + "    "):
            m = re.match(r"'(\\.|[^\\'])'", text[i:])
            blank(i, i + len(m.group(0)))
            i += len(m.group(0))
        else:
            i += 1
    return "".join(out)


def functions(path):
    text = path.read_text()
    cut = text.find("#[cfg(test)]")
    if cut >= 0:
        text = text[:cut]
    code = code_mask(text)
    for m in FN.finditer(code):
        # The signature ends at the first `{` (a body) or `;` (a declaration without one: a
        # trait item, extern) outside parentheses and brackets (`[u64; 4]` is a type).
        open_at, depth, k = -1, 0, m.end()
        while k < len(code):
            ch = code[k]
            if ch in "([":
                depth += 1
            elif ch in ")]":
                depth -= 1
            elif depth == 0 and ch in "{;":
                open_at = k if ch == "{" else -1
                break
            k += 1
        if open_at < 0:
            continue
        depth, k = 0, open_at
        while k < len(code):
            if code[k] == "{":
                depth += 1
            elif code[k] == "}":
                depth -= 1
                if depth == 0:
                    break
            k += 1
        first = code.count("\n", 0, m.start()) + 1
        last = code.count("\n", 0, k) + 1
        yield last - first + 1, first, m.group(1)


def main(argv):
    count = int(argv[0]) if argv and argv[0].isdigit() else 15
    roots = [a for a in argv if not a.isdigit()] or sorted(str(p) for p in pathlib.Path("crates").glob("*/src"))
    rows = []
    for root in roots:
        for f in sorted(pathlib.Path(root).rglob("*.rs")):
            if f.name == "tests.rs":
                continue
            rows += [(lines, f"{f}:{line}", name) for lines, line, name in functions(f)]
    for lines, where, name in sorted(rows, key=lambda r: (-r[0], r[1]))[:count]:
        print(f"{lines:5d}  {where}  {name}")


if __name__ == "__main__":
    main(sys.argv[1:])
