#!/usr/bin/env python3
"""
Move multi-line docstring summaries to the second line (pydocstyle D213, ament style).

ament_pep257's 'ament' convention ignores D212 and so enforces D213: a docstring that spans
several lines opens with the triple quotes alone on their line, the summary on the next line.
This rewrites module, class and function docstrings that put the summary right after the
opening quotes, in place. One-line docstrings are left alone. Other docstring findings (D401
imperative mood, D403 capitalisation, ...) need a person.

Usage: python3 tools/fix_docstrings.py FILE.py [FILE.py ...]   (prints the files it changed)
"""

import ast
import io
import re
import sys
import tokenize

_OPENING = re.compile(r'([rRuU]?)("""|\'\'\')')


def _docstring_rows(tree):
    """Return the first rows of module, class and function docstrings."""
    rows = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if (body and isinstance(body[0], ast.Expr)
                    and isinstance(body[0].value, ast.Constant)
                    and isinstance(body[0].value.value, str)):
                rows.add(body[0].value.lineno)
    return rows


def fix_source(source):
    """Return source with every multi-line docstring's summary on its second line."""
    rows = _docstring_rows(ast.parse(source))
    edits = []
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type != tokenize.STRING or tok.start[0] not in rows or '\n' not in tok.string:
            continue
        match = _OPENING.match(tok.string)
        if not match:
            continue
        rest_of_line = tok.string[match.end():].split('\n', 1)[0]
        if not rest_of_line.strip():
            continue
        edits.append((tok.start[0], tok.start[1], match.end()))
    if not edits:
        return source
    lines = source.splitlines(keepends=True)
    for row, col, opening in sorted(edits, reverse=True):
        line = lines[row - 1]
        split = col + opening
        indent = line[:col] if not line[:col].strip() else ' ' * col
        lines[row - 1] = line[:split] + '\n' + indent + line[split:].lstrip(' ')
    return ''.join(lines)


def main(argv=None):
    """Fix the files named in argv; return 0."""
    for path in (sys.argv[1:] if argv is None else argv):
        with open(path, encoding='utf-8') as f:
            source = f.read()
        fixed = fix_source(source)
        if fixed != source:
            with open(path, 'w', encoding='utf-8') as f:
                f.write(fixed)
            print(path)
    return 0


if __name__ == '__main__':
    sys.exit(main())
