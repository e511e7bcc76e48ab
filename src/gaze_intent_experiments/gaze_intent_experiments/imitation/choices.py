"""The command lines' comma-separated choices (--kinds, --conditions)."""
from typing import Iterable, List


def parse_choices(text: str, choices: Iterable[str], what: str) -> List[str]:
    """The items of a comma-separated list, each one of `choices`; ValueError naming the first
    that is not (`what` names the option's items, e.g. "kind")."""
    known = list(choices)
    items = [x.strip() for x in text.split(",") if x.strip()]
    bad = [x for x in items if x not in known]
    if bad or not items:
        got = bad[0] if bad else text
        raise ValueError("unknown %s %r (of %s)" % (what, got, ", ".join(known)))
    return items
