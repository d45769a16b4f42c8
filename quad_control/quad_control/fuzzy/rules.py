"""
Mamdani rules written as readable strings.

Example: ``if e_dot is positive and e is zero then u is negative``. Grammar:
``if <input> is <set> ((and | or) <input> is <set>)* then <output> is <set>``.
Keywords are case-insensitive; one rule uses one connective (mixing ``and`` and ``or`` would
need precedence rules, so it is refused: write two rules instead, OR across rules is the
aggregation anyway). An input appears at most once per rule.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

KEYWORDS = frozenset({'if', 'then', 'is', 'and', 'or', 'not'})

_FORM = "'if <input> is <set> [and|or <input> is <set> ...] then <output> is <set>'"


@dataclass(frozen=True)
class Rule:
    """One parsed rule: antecedent clauses joined by ``connective``, one consequent set."""

    antecedents: tuple[tuple[str, str], ...]
    connective: str
    consequent: str
    text: str = ''


def _allowed(names: Sequence[str]) -> str:
    return ', '.join(names)


def parse_rule(text: str, inputs: Mapping[str, Sequence[str]], output: str,
               output_sets: Sequence[str]) -> Rule:
    """
    Parse and check one rule against the system's input sets and output sets.

    Raises ValueError with a one-line reason (the caller adds file and key path).
    """
    if not isinstance(text, str):
        raise ValueError(f'must be a string of the form {_FORM}')
    words = text.split()
    low = [w.lower() for w in words]
    if not low or low[0] != 'if' or low.count('then') != 1:
        raise ValueError(f'must have the form {_FORM}')
    cut = low.index('then')
    head, tail = words[1:cut], words[cut + 1:]
    if len(tail) != 3 or tail[1].lower() != 'is':
        raise ValueError(f"consequent must read '{output} is <set>', got {' '.join(tail)!r}")
    if tail[0] != output:
        raise ValueError(f'unknown output {tail[0]!r}; allowed: {output}')
    if tail[2] not in output_sets:
        raise ValueError(f'unknown set {tail[2]!r} of output {output!r}; '
                         f'allowed: {_allowed(output_sets)}')
    if len(head) % 4 != 3:
        raise ValueError("antecedent must be clauses '<input> is <set>' joined by and/or; "
                         f'expected {_FORM}')
    clauses: list[tuple[str, str]] = []
    connectives = set()
    for k in range(0, len(head), 4):
        name, is_word, set_name = head[k:k + 3]
        if k:
            connectives.add(head[k - 1].lower())
        if is_word.lower() != 'is':
            raise ValueError(f"expected 'is' after {name!r}, got {is_word!r}")
        if name not in inputs:
            raise ValueError(f'unknown input {name!r}; allowed: {_allowed(list(inputs))}')
        if set_name not in inputs[name]:
            raise ValueError(f'unknown set {set_name!r} of input {name!r}; '
                             f'allowed: {_allowed(inputs[name])}')
        if any(name == c[0] for c in clauses):
            raise ValueError(f'input {name!r} appears twice; allowed: each input at most once')
        clauses.append((name, set_name))
    if not connectives <= {'and', 'or'}:
        bad = sorted(connectives - {'and', 'or'})
        raise ValueError(f"clauses must be joined by 'and' or 'or', got {bad[0]!r}")
    if len(connectives) > 1:
        raise ValueError("mixes 'and' and 'or'; allowed: one connective per rule")
    return Rule(tuple(clauses), connectives.pop() if connectives else 'and', tail[2], text)
