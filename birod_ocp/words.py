"""Words and numbers in messages, for every floor: counts with their nouns, values to the digits
their accuracy holds. (cli_common re-exports both for the commands.)"""
from __future__ import annotations

import math

__all__ = ["plural", "at_accuracy"]


def plural(n, word: str, many: str | None = None) -> str:
    """'1 design variable', '2 design variables', plural(3, 'equilibrium', 'equilibria'); an
    integral float prints as an int ('1 NLP built', not '1.0')."""
    if isinstance(n, float) and n.is_integer():
        n = int(n)
    return f"{n} {word if n == 1 else (many or word + 's')}"


def at_accuracy(value: float, accuracy: float | None) -> str:
    """`value` to the digits `accuracy` (an absolute error bound > 0) justifies: 3.2569690 for
    3.2569690263 known to 6e-7; '%.6g' without a usable accuracy."""
    value = float(value)
    if accuracy is None or not math.isfinite(accuracy) or accuracy <= 0 or not math.isfinite(value):
        return f"{value:.6g}"
    e = math.floor(math.log10(accuracy))
    if e < 0:
        return f"{value:.{-e}f}"
    return f"{round(value, -e):.0f}"
